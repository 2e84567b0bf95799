"""Snapshots of a running episode of ``ShadowHandoverEnv``: save the whole session at a step,
restore it later (in the same env or another one built with the same physics arguments), and the
episode goes on bit for bit as it would have.

What a snapshot holds, and why each part:

- **Physics.**  MuJoCo's integration state (``mjSTATE_INTEGRATION``: time, qpos, qvel, act, warm
  start, ctrl, applied forces, equality switches, mocap) *before the last substep* of the step
  that led to the snapshot (``World.keep_last_substep_state``).  The next sample reads quantities
  that ``mj_step`` derived at the start of its last substep (the contact sensors, the frames, the
  grip constraint's force); an ``mj_forward`` at the end state would derive them at another
  state.  Restoring replays that one substep (``World.replay_last_substep``), which rebuilds them
  exactly.
- **The model's run-time fields.**  The person writes the grip's friction and the arm's force
  range into the model, the controller switches the finger actuators to torque mode:
  ``MODEL_FIELDS`` are copied whole (a few hundred numbers).  (The v2 person's arm damping and grip
  link are set once, when the world is built, the same in every env of the version.)
- **Python state.**  Every attribute of the session, its effort controller, the person, the force
  source and its BioTac array (noise state, drift, tare, warm-up clock), the observation window and
  the outcome tracker, deep-copied (the person's in one copy, so that its current grip is still
  one of its events); an array attribute that is a view of another saved one (the BioTac's state
  fields are views of one buffer) is left out, since restoring the buffer in place restores it.  The world the objects point to is not copied: it is the env's own.
- **The generator.**  The env's ``np_random`` (the BioTac draws its noise from it every sample):
  its bit generator's state.

A snapshot at step 0 is not needed: ``reset`` with the episode's seed and scenario is one.  To
restore a snapshot, reset the env with the episode's seed and scenario (which builds the
episode's objects: its person, force source, tracker), then ``restore``.  Snapshots are plain
data (numpy arrays, dicts, dataclasses) and pickle.

This module reads the env's private members (its session, tracker, observation builder): it is
the env's snapshot, kept beside it so that ``env`` stays the orchestration only.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

MODEL_FIELDS = ("dof_frictionloss", "actuator_forcerange", "actuator_gainprm", "actuator_biasprm")
# attributes that point to shared objects (restored through their own entries, or the world)
_SESSION_SKIP = ("world", "force_source", "effort", "servo", "person", "person_model", "grasp_params")
_SKIP = {"session": _SESSION_SKIP, "effort": (), "person": ("world",), "force_source": ("sensors",),
         "sensors": ("_rng",), "observations": (), "tracker": ()}


@dataclass
class Snapshot:
    """The whole state of an episode after ``step`` env steps (see the module docstring)."""

    step: int
    physics_before_last_substep: np.ndarray  # mjSTATE_INTEGRATION, before the step's last substep
    model: dict[str, np.ndarray]  # MODEL_FIELDS
    objects: dict[str, dict]  # per part (``_SKIP``'s keys): its attributes, deep-copied
    rng_state: dict  # the env's np_random bit generator state

    def nbytes(self) -> int:
        """Its pickled size (bytes)."""
        import pickle

        return len(pickle.dumps(self, protocol=pickle.HIGHEST_PROTOCOL))


def _parts(env) -> dict[str, object]:
    """The env's Python objects that hold episode state, by ``_SKIP``'s names (the BioTac array
    only with the BioTac force source)."""
    session = env._session
    parts = {"session": session, "effort": session.effort, "person": session.person,
             "force_source": session.force_source, "observations": env.observations, "tracker": env._tracker}
    sensors = getattr(session.force_source, "sensors", None)
    if sensors is not None:
        parts["sensors"] = sensors
    return parts


def start_recording(env) -> None:
    """Make the env's world keep what a snapshot needs at every step (``World.keep_last_substep_state``;
    the physics runs the same substeps, split in two calls).  Call after ``reset``."""
    env._session.world.keep_last_substep_state = True


def stop_recording(env) -> None:
    env._session.world.keep_last_substep_state = False


def take(env, step: int) -> Snapshot:
    """The snapshot of ``env`` (unwrapped ``ShadowHandoverEnv``) now, after ``step`` env steps of
    an episode that is not finished, stepped with ``start_recording`` on."""
    world = env._session.world
    if env._finished:
        raise ValueError("take: the episode has ended; snapshots are of running episodes")
    if step < 1 or world.last_substep_state is None or not world.keep_last_substep_state:
        raise ValueError("take: needs step >= 1 of an episode stepped with start_recording(env) on "
                         "(step 0 is reset itself)")
    objects = {name: _attributes(part, _SKIP[name]) for name, part in _parts(env).items()}
    return Snapshot(step, world.last_substep_state.copy(),
                    {name: getattr(world.model, name).copy() for name in MODEL_FIELDS},
                    copy.deepcopy(objects), copy.deepcopy(env.np_random.bit_generator.state))


def _attributes(part, skip: tuple[str, ...]) -> dict:
    """``part``'s attributes but ``skip`` and the arrays that are views of another of them."""
    attributes = {key: value for key, value in vars(part).items() if key not in skip}
    bases = {id(value) for value in attributes.values() if isinstance(value, np.ndarray)}
    return {key: value for key, value in attributes.items()
            if not (isinstance(value, np.ndarray) and id(value.base) in bases)}


def _restore_attributes(part, saved: dict) -> None:
    """Write ``saved`` (already a private copy) into ``part``: arrays in place when the live one
    has the same shape and dtype (views of one buffer, as the BioTac's state, stay views), every
    other value assigned."""
    state = vars(part)
    for key, value in saved.items():
        live = state.get(key)
        if (isinstance(value, np.ndarray) and isinstance(live, np.ndarray) and live.shape == value.shape
                and live.dtype == value.dtype):
            live[...] = value
        else:
            state[key] = value


def restore(env, snapshot: Snapshot) -> None:
    """Put ``env`` in the state of ``snapshot``.  The env must have been reset with the episode's
    seed and scenario since (it builds the episode's objects); it may be another env built with
    the same arguments."""
    parts = _parts(env)
    if set(parts) != set(snapshot.objects):
        raise ValueError(f"restore: the env's parts {sorted(parts)} are not the snapshot's "
                         f"{sorted(snapshot.objects)} (another force source?)")
    world = env._session.world
    for name, value in snapshot.model.items():
        getattr(world.model, name)[...] = value
    world.replay_last_substep(snapshot.physics_before_last_substep)
    world.last_substep_state = snapshot.physics_before_last_substep.copy()
    objects = copy.deepcopy(snapshot.objects)
    for name, part in parts.items():
        _restore_attributes(part, objects[name])
    env.np_random.bit_generator.state = copy.deepcopy(snapshot.rng_state)
    env._finished = False
