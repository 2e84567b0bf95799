"""Model selection on the ``validation`` suite only.

Training and selection may look at one suite: ``validation`` (``handover_gym.suites``: "the only
suite tuning may look at").  ``validation_scenarios`` is the one door to it and refuses every other
name, so ``test``, ``holdout-objects``, ``noise-stress``, ``receivers``, ``unintended-grasps`` and
``paper`` can never leak into a checkpoint choice.

An episode counts as a **success** when it ends well: ``handover`` (released during the pull) or
``held`` (no pull, never released).  Episode ``i`` of the slice is played with seed
``SELECTION_SEED + i``, as the harness does, so every evaluation of a run faces the same episodes.
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path
from typing import Callable

import numpy as np

from handover_gym.env import ShadowHandoverEnv
from handover_gym.scenarios import Scenario
from handover_gym.suites import load_suite

SELECTION_SUITE = "validation"
SUCCESS_STATUSES = ("handover", "held")
SELECTION_SEED = 0  # the harness's default seed: episode i is played with seed i


def validation_scenarios(suite: str = SELECTION_SUITE, episodes: int | None = None) -> list[Scenario]:
    """The first ``episodes`` scenarios of the validation suite (all when None); any other suite
    name raises ValueError."""
    if suite != SELECTION_SUITE:
        raise ValueError(f"suite: model selection may read only {SELECTION_SUITE!r}, got {suite!r}")
    scenarios = load_suite(SELECTION_SUITE)
    if episodes is not None:
        if not 1 <= episodes <= len(scenarios):
            raise ValueError(f"episodes must be in [1, {len(scenarios)}], got {episodes}")
        scenarios = scenarios[:episodes]
    return scenarios


def play(env: ShadowHandoverEnv, reset: Callable[[], None], act: Callable[[np.ndarray], int],
         scenario: Scenario, seed: int) -> str:
    """One episode of ``scenario``; returns its status (``"truncated"`` if the physics failed)."""
    observation, _ = env.reset(seed=seed, options={"scenario": scenario})
    reset()
    while True:
        observation, _, terminated, truncated, info = env.step(act(observation))
        if terminated:
            return info["outcome"]["status"]
        if truncated:
            return "truncated"


def evaluate_on_validation(reset: Callable[[], None], act: Callable[[np.ndarray], int], episodes: int,
                           env_kwargs: dict | None = None, suite: str = SELECTION_SUITE) -> dict:
    """``{"success_rate", "handover_rate", "statuses": {status: count}, "episodes"}`` of a policy
    given as its ``reset`` and ``act`` on the first ``episodes`` validation scenarios."""
    scenarios = validation_scenarios(suite, episodes)
    env = ShadowHandoverEnv(**(env_kwargs or {}))
    statuses = Counter(play(env, reset, act, s, SELECTION_SEED + i) for i, s in enumerate(scenarios))
    env.close()
    n = len(scenarios)
    return {"success_rate": sum(statuses[s] for s in SUCCESS_STATUSES) / n,
            "handover_rate": statuses["handover"] / n, "statuses": dict(statuses), "episodes": n}


def read_log(path: Path) -> list[dict]:
    """The evaluations of a run (``evaluations.jsonl``, one JSON object per line); a last line cut
    short by a kill is ignored."""
    if not path.exists():
        return []
    entries = []
    for line in path.read_text().splitlines():
        try:
            entries.append(json.loads(line))
        except ValueError:
            break
    return entries
