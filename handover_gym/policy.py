"""The one interface every release policy implements (baselines, learned agents, user code).

A release policy is reset at the start of every episode and maps each observation of the
environment to an action, 0 hold or 1 release.  It sees exactly what an RL agent sees — nothing
from ``info`` — so the comparisons are fair.  It lives in the environment's package so that both
``baselines/`` and ``train/`` can implement it without importing each other.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class ReleasePolicy(Protocol):
    name: str

    def reset(self) -> None:
        """Start of an episode (a recurrent policy clears its state here)."""

    def act(self, observation: np.ndarray) -> int:
        """0 keep holding, 1 release."""
