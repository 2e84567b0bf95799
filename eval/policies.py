"""The policy lookup of the harness and the CLI: every release policy by name.

It sits in ``eval/`` (above ``baselines/`` and ``train/``) so that neither policy folder imports the
other: ``baselines.make_baseline`` builds the non-learned rules, and the learned agents are added
here as ``train/`` provides them.
"""

from __future__ import annotations

from baselines import BASELINES, make_baseline
from handover_gym.policy import ReleasePolicy

POLICIES = BASELINES


def make_policy(name: str) -> ReleasePolicy:
    """A release policy by name (``NAME@VALUE`` overrides a baseline's tuned parameter)."""
    return make_baseline(name)
