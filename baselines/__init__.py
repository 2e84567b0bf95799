"""Release policies that are not learned: the paper's GMM–Bayes rule (Algorithm 1) and simple rules.

A release policy is reset at the start of every episode and maps each observation of the
environment (``features`` mode, the paper's signals; see ``handover_gym.observations``) to an action,
0 hold or 1 release.  Baselines see exactly what an RL agent sees — nothing from ``info`` — so the
comparisons are fair.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np


class ReleasePolicy(Protocol):
    name: str

    def reset(self) -> None:
        """Start of an episode."""

    def act(self, observation: np.ndarray) -> int:
        """0 keep holding, 1 release."""


POLICIES = ("never", "threshold", "load-share", "gmm-bayes", "gmm-ml")


def make_policy(name: str) -> ReleasePolicy:
    """A policy by name; ``NAME@VALUE`` overrides its tuned parameter (``threshold@0.45``: Δf in N;
    ``load-share@0.5``: the load fraction; ``gmm-bayes@0.97``, ``gmm-ml@0.9``: the threshold th)."""
    from baselines.gmm_bayes import GmmBayesPolicy, load_model
    from baselines.rules import LoadChangeThreshold, LoadShare, NeverRelease

    base, _, value = name.partition("@")
    if base not in POLICIES or (value and base == "never"):
        raise ValueError(f"policy must be one of {POLICIES} (optionally NAME@VALUE), got {name!r}")
    try:
        parameter = float(value) if value else None
    except ValueError:
        raise ValueError(f"policy {name!r}: the value after '@' must be a number") from None
    if base == "never":
        policy = NeverRelease()
    elif base == "threshold":
        policy = LoadChangeThreshold() if parameter is None else LoadChangeThreshold(threshold_N=parameter)
    elif base == "load-share":
        policy = LoadShare() if parameter is None else LoadShare(fraction=parameter)
    elif base == "gmm-bayes":
        model = load_model()
        policy = GmmBayesPolicy(model if parameter is None else model.with_thresholds(posterior=parameter))
    else:
        model = load_model()
        policy = GmmBayesPolicy(model if parameter is None else model.with_thresholds(ml=parameter), recursive=False)
    policy.name = name
    return policy
