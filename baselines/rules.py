"""Rule baselines: never release, quick release on a load change, and load sharing.

All read the ``features`` observation (forces divided by ``FORCE_SCALE_N``) through its named
fields: ``LOAD``, the load force ᴮf_L = Σ_j ᴮf_j, and ``LOAD_CHANGE``, the paper's event statistic
Δᴮf_L (Algorithm 1, line 5).
"""

from __future__ import annotations

import numpy as np

from handover_gym.observations import FORCE_SCALE_N, LOAD, LOAD_CHANGE


class NeverRelease:
    """Holds whatever happens: the lower bound of a handover benchmark (every pull is missed)."""

    name = "never"

    def reset(self) -> None:
        """Nothing to forget."""

    def act(self, observation: np.ndarray) -> int:
        return 0


class LoadChangeThreshold:
    """Quick release: let go at the first sample whose load-force change Δᴮf_L exceeds
    ``threshold_N`` (the paper's event detector alone, without telling pulls from pushes)."""

    name = "threshold"

    # 0.8 N: chosen on the validation suite by ``handover tune`` (success rate 66.5 %, candidates
    # 0.3-1.3 N; see baselines.tuning)
    def __init__(self, threshold_N: float = 0.8):
        self.threshold = threshold_N / FORCE_SCALE_N

    def reset(self) -> None:
        """Stateless."""

    def act(self, observation: np.ndarray) -> int:
        return int(observation[LOAD_CHANGE] > self.threshold)


class LoadShare:
    """Load sharing after Chan et al. 2013: the receiver taking the object lifts its weight off the
    giver's hand, so release when the hand's share of the load — the current load force projected
    on the load of the settled grasp (the object's weight), over that load — stays below
    ``fraction`` for ``samples`` consecutive samples."""

    name = "load-share"

    # fraction 0.6: chosen on the validation suite by ``handover tune`` (success rate 58 %,
    # candidates 0.3-0.75); 3 samples (30 ms) so that one noisy sample does not release
    def __init__(self, fraction: float = 0.6, samples: int = 3):
        self.fraction, self.samples = fraction, samples
        self.reference: np.ndarray | None = None
        self.below = 0

    def reset(self) -> None:
        self.reference, self.below = None, 0

    def act(self, observation: np.ndarray) -> int:
        load = np.asarray(observation[LOAD], dtype=float)
        if self.reference is None:
            self.reference = load.copy()
        share = float(load @ self.reference) / max(float(self.reference @ self.reference), 1e-12)
        self.below = self.below + 1 if share < self.fraction else 0
        return int(self.below >= self.samples)
