"""``handover ship-grasps``: settle the grasps that ship with the package (``handover_gym.shipped_grasps``).

The worlds: every version's default sampler (v1's and v2's person, each sampler's objects) and
the shipped suites' objects with the latest version's person.  Run it after changing anything a
settled grasp depends on (``tests/test_shipped_grasps.py`` fails until then).
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from handover_gym.env import LATEST_VERSION, VERSIONS
from handover_gym.objects import ObjectSpec
from handover_gym.person import Person
from handover_gym.shipped_grasps import DATA_FILE, GRASPS_PER_OBJECT, sampler_objects, write_shipped_grasps
from handover_gym.suites import SUITES, load_suite

DEFAULT_OUT = Path(__file__).resolve().parents[1] / "handover_gym" / "data" / DATA_FILE


def shipped_worlds() -> list[tuple[type[Person], ObjectSpec]]:
    """The (person model, object) pairs whose grasps ship, without repeats."""
    pairs = [(version.person_model, obj) for version in VERSIONS.values() for obj in sampler_objects(version.sampler)]
    latest = VERSIONS[LATEST_VERSION].person_model
    pairs += [(latest, scenario.object) for name in SUITES for scenario in load_suite(name)]
    return list(dict.fromkeys(pairs))


def ship_grasps(out: Path | None = None) -> dict:
    """Settle and write the shipped grasps to ``out`` (default: the package's file); returns what was written."""
    out = DEFAULT_OUT if out is None else out
    count = write_shipped_grasps(out, shipped_worlds())
    return {"file": str(out), "worlds": count, "grasps_per_world": GRASPS_PER_OBJECT, "bytes": out.stat().st_size,
            "mujoco": mujoco.__version__, "numpy": np.__version__}
