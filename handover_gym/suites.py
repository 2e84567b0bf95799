"""The benchmark's fixed scenario suites, written by one command from fixed seeds.

=================  =====  ==========================================================================
suite              size   what
=================  =====  ==========================================================================
paper              20     the paper's protocol (``scenarios.paper_protocol``, seed 0)
validation         200    the training distribution (seed 1001); the only suite tuning may look at
test               1000   the training distribution (seed 2002)
holdout-objects    200    the training distribution on the held-out sphere and bar (seed 3003)
noise-stress       200    the training distribution with 5x sensor noise and drift (seed 4004)
receivers          200    every episode ends in a pull by a slow, weak or late-pulling receiver
                          (``RECEIVERS_RANGES``, seed 5005)
unintended-grasps  200    every non-pull event an unintended grasp; half the episodes end in a pull
                          (``UNINTENDED_GRASPS_RANGES``, seed 6006)
=================  =====  ==========================================================================

``handover make-suites --out eval/suites`` regenerates them bit for bit; the files ship in the
``eval`` package.  A suite file is ``{"name", "seed", "description", "scenarios": [...]}``;
``load_suite`` also accepts a plain JSON list of scenarios.
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import json
from pathlib import Path

import numpy as np

from handover_gym.objects import HOLDOUT_SHAPES
from handover_gym.scenarios import SamplerRanges, Scenario, SensorSpec, paper_protocol, sample

SUITES = {
    "paper": (0, 20, "the paper's protocol, Sec. III-B"),
    "validation": (1001, 200, "training distribution; the only suite tuning may look at"),
    "test": (2002, 1000, "training distribution"),
    "holdout-objects": (3003, 200, "training distribution on the held-out shapes (sphere, bar)"),
    "noise-stress": (4004, 200, "training distribution with 5x BioTac noise and drift"),
    "receivers": (5005, 200, "slow, weak and late-pulling receivers; every episode ends in a pull"),
    "unintended-grasps": (6006, 200, "grasps that end without a handover; half the episodes end in a pull"),
}
NOISE_STRESS_SCALE = 5.0
# Slow (grip built in 0.8-1.5 s, beyond the training's typical few hundred ms), weak (2.5-4x the
# object's weight: per frictional axis 1.4-2.3x) and late (0.4-1.0 s from closing to pulling).
RECEIVERS_RANGES = SamplerRanges(pull_probability=1.0, grip_time_s=(0.8, 1.5), grip_capacity_weights=(2.5, 4.0),
                                 lead_s=(0.4, 1.0))
UNINTENDED_GRASPS_RANGES = SamplerRanges(grasp_probability=1.0, pull_probability=0.5)
_RANGES = {"holdout-objects": SamplerRanges(shapes=HOLDOUT_SHAPES), "receivers": RECEIVERS_RANGES,
           "unintended-grasps": UNINTENDED_GRASPS_RANGES}


def build_suite(name: str) -> list[Scenario]:
    if name not in SUITES:
        raise ValueError(f"suite must be one of {list(SUITES)}, got {name!r}")
    seed, size, _ = SUITES[name]
    if name == "paper":
        return paper_protocol(seed)
    rng = np.random.default_rng(seed)
    ranges = _RANGES.get(name, SamplerRanges())
    scenarios = [sample(rng, ranges) for _ in range(size)]
    if name == "noise-stress":
        stressed = SensorSpec(noise_scale=NOISE_STRESS_SCALE, drift_scale=NOISE_STRESS_SCALE)
        scenarios = [dataclasses.replace(s, sensor=stressed) for s in scenarios]
    return scenarios


def write_suites(out_dir: Path) -> dict:
    out_dir.mkdir(parents=True, exist_ok=True)
    sizes = {}
    for name, (seed, _, description) in SUITES.items():
        scenarios = build_suite(name)
        payload = {"name": name, "seed": seed, "description": description,
                   "scenarios": [s.to_dict() for s in scenarios]}
        (out_dir / f"{name}.json").write_text(json.dumps(payload, indent=1) + "\n")
        sizes[name] = len(scenarios)
    return sizes


def read_json(path) -> object:
    """The JSON content of the file at ``path``; a file that is not UTF-8 JSON (an empty one
    included) raises ValueError naming it."""
    try:
        return json.loads(path.read_bytes().decode("utf-8"))
    except ValueError as err:  # UnicodeDecodeError and JSONDecodeError are ValueErrors
        raise ValueError(f"{path}: not a UTF-8 JSON file ({err})") from None


def load_suite(name_or_path: str | Path) -> list[Scenario]:
    """A shipped suite by name, or any JSON file of scenarios (a list, or an object with
    ``scenarios``); every scenario is validated."""
    path = Path(name_or_path)
    if str(name_or_path) in SUITES:
        path = importlib.resources.files("eval") / "suites" / f"{name_or_path}.json"
    elif not (path.suffix == ".json" and path.exists()):
        raise ValueError(f"suite must be one of {list(SUITES)} or a path to a .json file, got {name_or_path!r}")
    data = read_json(path)
    items = data.get("scenarios") if isinstance(data, dict) else data
    if not isinstance(items, list):
        raise ValueError(f"{path}: a suite file holds a list of scenarios or an object with a 'scenarios' list")
    scenarios = []
    for k, item in enumerate(items):
        try:
            scenarios.append(Scenario.from_dict(item))
        except ValueError as err:
            raise ValueError(f"{path}: scenarios[{k}]: {err}") from None
    return scenarios
