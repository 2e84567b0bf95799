"""The fingerprint of the world that makes an episode: what a recording (``handover_gym.replay``)
was made by, so that a recording from another world is refused instead of replayed.

A recorded episode, its snapshots and its release labels hold only for the world that played them:
change one constant of the person and the same release drops where it handed over.  The
fingerprint is a SHA-256 over

- **the resolved env arguments**: the version as a number (never ``{}`` for "the latest": the day
  the default version moves, an old recording must not look current), controller, force source,
  noise scale, patience, force limit, the sampler's ranges, the reward spec, the object, the grasp
  bank's size, and what the version fixes (the person's model by name, the BioTac settings);
- **the world's constants**: every module-level constant (an upper-case name holding a number,
  string, tuple, list, dict, array or dataclass) of the modules that make an episode
  (``WORLD_MODULES``: the hand, objects, tripod, world, grasp, controller, scenarios, person and
  receiver, session, BioTac model and estimator, observations, outcome, versions, env), and the
  defaults of their dataclasses' fields, but for ``INTERFACE_CONSTANTS``: the names that shape only
  what a policy is shown of an episode (the observation modes, their windows), which a recording
  rebuilds for any mode and window from its per-sample rows;
- **the compiled model**: ``shipped_grasps.grasp_key`` of the world of the sampler's first object
  (every numeric array of the ``MjModel``, floats as float32, the options, the grasp's and servo's
  settings), as the shipped grasps are keyed;
- **the package data**: the BioTac electrode table and the shipped settled grasps (their bytes);
- **the physics engine**: MuJoCo's version (another build integrates the same model otherwise).

Floats enter as float32 (as ``grasp_key`` does), so that a constant computed at import (a
``deg2rad``) hashes alike on any machine of the kind while an edited value changes the hash.
The code version (``handover_gym.__version__``) is kept beside the hash: a recording names both,
and ``check_matches`` refuses a mismatch of either in one line that names both sides, unless
``READS_RECORDINGS_OF`` holds the pair (the recording's world, this code's world) with the reason
the episodes still hold, and the check that showed it.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib
import json
from importlib import resources

import mujoco
import numpy as np

from handover_gym.versions import world_version

WORLD_MODULES = ("hand", "objects", "tripod", "world", "grasp", "control", "scenarios", "person", "session",
                 "biotac", "sensing", "observations", "outcome", "versions", "env")
DATA_FILES = ("biotac_electrodes.csv", "settled_grasps.npz")
# the observation interface: which modes and windows a policy may be shown, never what an episode records
# (a recording stores per-sample rows, recorded with a fixed mode and window: replay.episodes.recording_env)
INTERFACE_CONSTANTS = frozenset({"OBSERVATION_MODES", "RAW_MODES", "DEFAULT_OBSERVATION", "DEFAULT_WINDOW",
                                 "MAX_WINDOW", "CHANGE_FRACTIONS", "MIN_CHANGES_WINDOW"})
# {(a recording's world sha256, this code's world sha256): why its episodes and labels hold here}.  An entry
# names both worlds whole, so that any further change of either side refuses the recording again.
READS_RECORDINGS_OF = {
    ("b5dc7cdc22aa0fb6554830bebdfeb87f9eeafd693b705528d6d52f9ea699c912",
     "59ba4d032bc805d139a2073121d32b81a5127bdd6d8c8e1c51e04222f717341a"): (
        "v3 before the observation mode raw_changes and INTERFACE_CONSTANTS: the two worlds differ only in "
        "the observation interface's names; checked: validation's first 40 episodes recorded anew by this "
        "code (handover record --suite validation --first 40) equal the stored ones in every array (forces, "
        "raw, time, ground truth, labels)"),
}


def _canonical(value):
    """A JSON-able, machine-independent form of a constant (None: not data, left out)."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return format(float(np.float32(value)), ".9g")
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "f":
            value = value.astype(np.float32)
        return {"array": str(value.dtype), "shape": list(value.shape), "sha256": hashlib.sha256(value.tobytes()).hexdigest()}
    if isinstance(value, (tuple, list, set, frozenset)):
        items = [_canonical(v) for v in value]
        return sorted(items, key=json.dumps) if isinstance(value, (set, frozenset)) else items
    if isinstance(value, dict):
        return {str(k): _canonical(v) for k, v in sorted(value.items(), key=lambda kv: str(kv[0]))}
    if isinstance(value, type):
        return f"{value.__module__}.{value.__qualname__}"
    if dataclasses.is_dataclass(value):
        return {"dataclass": type(value).__qualname__,
                "fields": {f.name: _canonical(getattr(value, f.name)) for f in dataclasses.fields(value)}}
    return None


def _module_constants(name: str) -> dict:
    module = importlib.import_module(f"handover_gym.{name}")
    constants = {key: _canonical(value) for key, value in vars(module).items()
                 if key.isupper() and not key.startswith("_") and key not in INTERFACE_CONSTANTS}
    defaults = {}
    for key, value in vars(module).items():
        if isinstance(value, type) and dataclasses.is_dataclass(value) and value.__module__ == module.__name__:
            defaults[key] = {f.name: _canonical(f.default) for f in dataclasses.fields(value)
                             if f.default is not dataclasses.MISSING}
    return {"constants": {k: v for k, v in constants.items() if v is not None}, "dataclass_defaults": defaults}


@functools.cache
def world_constants() -> str:
    """The SHA-256 of every ``WORLD_MODULES`` constant and dataclass default (module docstring)."""
    table = {name: _module_constants(name) for name in WORLD_MODULES}
    return hashlib.sha256(json.dumps(table, sort_keys=True).encode()).hexdigest()


@functools.cache
def _data_files() -> dict[str, str]:
    return {name: hashlib.sha256(resources.files("handover_gym").joinpath("data", name).read_bytes()).hexdigest()
            for name in DATA_FILES}


def resolved_world(env) -> dict:
    """What ``env`` (a ``ShadowHandoverEnv``) fixes of the world, resolved (no defaults left implicit)."""
    version = world_version(env.version)
    return {"version": int(env.version), "person_model": _canonical(version.person_model),
            "biotac": _canonical(version.biotac_params()), "controller": env.controller_name,
            "force_source": env.force_source_name, "noise_scale": _canonical(env.noise_scale),
            "patience_s": _canonical(env.patience_s), "force_limit_N": _canonical(env.force_limit_N),
            "sampler": _canonical(env.sampler), "reward": _canonical(env.reward_spec),
            "object": None if env.object_spec is None else env.object_spec.to_dict(),
            "grasp_bank_size": int(env.grasp_bank_size)}


@functools.cache
def _model_key(version: int, controller: str, object_json: str) -> str:
    from handover_gym.objects import ObjectSpec
    from handover_gym.session import GraspSession
    from handover_gym.shipped_grasps import grasp_key

    session = GraspSession(ObjectSpec(**json.loads(object_json)), controller=controller,
                           force_source="oracle", version=version)
    return grasp_key(session.world, session.grasp_params, session.servo)


@dataclasses.dataclass(frozen=True)
class Fingerprint:
    """The world a recording was made by: ``sha256`` over ``world`` (the resolved arguments) and
    the rest of the module docstring's list, and the package's ``code_version``."""

    sha256: str
    code_version: str
    world: dict

    def describe(self) -> str:
        return f"world {self.sha256[:16]} (handover_gym {self.code_version}, v{self.world['version']})"


def of_env(env) -> Fingerprint:
    """The fingerprint of the world ``env`` (a ``ShadowHandoverEnv``) plays."""
    from handover_gym import __version__
    from handover_gym.shipped_grasps import sampler_objects

    world = resolved_world(env)
    obj = env.object_spec if env.object_spec is not None else sampler_objects(env.sampler)[0]
    parts = {"world": world, "constants": world_constants(), "data": _data_files(), "mujoco": mujoco.__version__,
             "model": _model_key(int(env.version), env.controller_name, json.dumps(obj.to_dict(), sort_keys=True))}
    digest = hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()
    return Fingerprint(digest, __version__, world)


def check_matches(stored: Fingerprint, current: Fingerprint, what: str) -> None:
    """Raise ValueError (one line naming both) unless ``stored`` is ``current``, or this code's world
    reads ``stored``'s recordings (``READS_RECORDINGS_OF``) at the same code version."""
    same_world = stored.sha256 == current.sha256 or (stored.sha256, current.sha256) in READS_RECORDINGS_OF
    if not same_world or stored.code_version != current.code_version:
        raise ValueError(f"{what} was made by {stored.describe()}, not by this code's {current.describe()}: "
                         "its episodes and labels do not hold here; record it anew (handover record)")
