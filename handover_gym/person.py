"""The person (receiver): turns perturbation events into forces and motions on the object.

As DESIGN.md describes it:

- **Non-pull events** come from a person who is not holding the object: a force (push, lateral,
  up, down) or a torque (rotate cw/ccw) applied at the object's centre of mass through
  ``xfrc_applied``.  A person pushes with the impedance of an arm, not with a force source: the
  hand aims for a displacement ``level(t) / k`` along the event's direction (``level`` the event's
  minimum-jerk profile, ``k`` the arm's stiffness) and pushes with
  ``max(0, k (level / k - d) - b ḋ)``, ``d`` the object's displacement along that direction since
  the event's onset.  Against a firm hold the push is the event's profile; if the object yields
  the push fades, as a real push does, instead of accelerating the object without end; and a push
  never pulls (it is one-sided).  Rotations work the same way about the event's axis with the
  rotational stiffness of a hand twisting a small object.
- **A pull** is a person who grasps the object and draws it out of the palm.  At the pull's onset
  the person's hand (a point mass on three slide joints, see ``world``) is brought to the object's
  centre and a soft connect constraint (the person's grip) is switched on.  The hand's position
  servos (an arm's stiffness ``PERSON_STIFFNESS_N_PER_M``) then track a set-point that moves out
  along the pull direction so that, against a firm hold, the pull force follows the event's
  profile: up to ``magnitude`` over the event's duration, then harder (the tug of war of a missed
  handover) until the servo's force limit.  Once the fingers let go, the object goes with the hand.

The person is updated once per control sample (the force is held between samples): human force
profiles are smooth at the 10 ms scale, so this costs nothing in fidelity and keeps Python out of
the physics substeps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from handover_gym.scenarios import PerturbationEvent
from handover_gym.world import PERSON_DAMPING_NS_PER_M, PERSON_STIFFNESS_N_PER_M, World

# A hand twisting a small object: full magnitude (0.05 N·m, a paper-like twist) at about 10 degrees
# of object rotation, and critically damped for an 80 g, 5 cm object.
PERSON_ROT_STIFFNESS_NM_PER_RAD = 0.3
PERSON_ROT_DAMPING_NMS_PER_RAD = 0.003


def _rotation_angle_about(axis_W: np.ndarray, rot_now: np.ndarray, rot_onset: np.ndarray) -> float:
    """Angle (rad) of the rotation from ``rot_onset`` to ``rot_now`` about ``axis_W`` (|angle| < 90°)."""
    rel = rot_now @ rot_onset.T
    vee = 0.5 * np.array([rel[2, 1] - rel[1, 2], rel[0, 2] - rel[2, 0], rel[1, 0] - rel[0, 1]])
    return math.asin(max(-1.0, min(1.0, float(vee @ axis_W))))


class Person:
    """Plays a list of events on a world.  ``apply(t)`` before each block of physics substeps."""

    def __init__(self, world: World, events: Sequence[PerturbationEvent]):
        self.world = world
        self.events = tuple(sorted(events, key=lambda e: e.start))
        self.pull = next((e for e in self.events if e.is_pull), None)
        self.pushes = tuple(e for e in self.events if not e.is_pull)
        self.grip_onset_pos_W: np.ndarray | None = None  # person-hand joint position when gripping
        # event index -> object position and orientation at the push's onset, push axis (world)
        self.push_onset_pose: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.pull_axis_W = np.zeros(3)

    def reset(self) -> None:
        """Person away from the object, not holding it, no force applied."""
        w, d = self.world, self.world.data
        d.xfrc_applied[w.object_body_id] = 0.0
        d.eq_active[w.person_grip_eq_id] = 0
        d.qpos[w.person_qpos_adr] = 0.0
        d.qvel[w.person_dof_adr] = 0.0
        d.ctrl[w.person_actuator_id] = 0.0
        self.grip_onset_pos_W = None
        self.push_onset_pose = {}

    def active_events(self, t: float) -> list[PerturbationEvent]:
        """Events in progress at ``t`` (a pull stays in progress from its onset on)."""
        return [e for e in self.events if e.start <= t and (e.is_pull or t < e.end)]

    def apply(self, t: float) -> None:
        """Set the person's forces (and, during a pull, the hand's set-point) for time ``t``."""
        w, d = self.world, self.world.data
        wrench_W = None
        for k, event in enumerate(self.pushes):
            if event.start <= t < event.end:
                push_W = self._push_wrench_W(k, event, t)
                wrench_W = push_W if wrench_W is None else wrench_W + push_W
        d.xfrc_applied[w.object_body_id] = 0.0 if wrench_W is None else wrench_W
        if self.pull is not None and t >= self.pull.start:
            if self.grip_onset_pos_W is None:
                self._grip()
            offset_m = self.pull.level(t) / PERSON_STIFFNESS_N_PER_M
            d.ctrl[w.person_actuator_id] = self.grip_onset_pos_W + offset_m * self.pull_axis_W

    def _push_wrench_W(self, k: int, event: PerturbationEvent, t: float) -> np.ndarray:
        """The one-sided impedance push (or twist) of event ``k`` at ``t``, world frame."""
        w, d = self.world, self.world.data
        body = w.object_body_id
        if k not in self.push_onset_pose:
            axis_W = w.palm_rot_W @ event.unit_direction_B()
            self.push_onset_pose[k] = (d.xpos[body].copy(), d.xmat[body].reshape(3, 3).copy(), axis_W)
        pos_onset, rot_onset, axis_W = self.push_onset_pose[k]
        vel = d.qvel[w.object_dof_adr:w.object_dof_adr + 6]  # free joint: linear (world), angular (local)
        wrench_W = np.zeros(6)
        if event.is_torque:
            rot_now = d.xmat[body].reshape(3, 3)
            angle = _rotation_angle_about(axis_W, rot_now, rot_onset)
            rate = float(axis_W @ (rot_now @ vel[3:]))
            twist = event.level(t) - PERSON_ROT_STIFFNESS_NM_PER_RAD * angle - PERSON_ROT_DAMPING_NMS_PER_RAD * rate
            wrench_W[3:] = max(0.0, twist) * axis_W
        else:
            shift = float(axis_W @ (d.xpos[body] - pos_onset))
            rate = float(axis_W @ vel[:3])
            push = event.level(t) - PERSON_STIFFNESS_N_PER_M * shift - PERSON_DAMPING_NS_PER_M * rate
            wrench_W[:3] = max(0.0, push) * axis_W
        return wrench_W

    def _grip(self) -> None:
        """The person's hand reaches the object's centre, matches its velocity, and closes."""
        w, d = self.world, self.world.data
        centre_W = d.xpos[w.object_body_id]
        self.grip_onset_pos_W = centre_W - w.person_park_pos_W
        d.qpos[w.person_qpos_adr] = self.grip_onset_pos_W
        d.qvel[w.person_dof_adr] = d.qvel[w.object_dof_adr:w.object_dof_adr + 3]
        d.ctrl[w.person_actuator_id] = self.grip_onset_pos_W
        d.eq_active[w.person_grip_eq_id] = 1
        self.pull_axis_W = w.palm_rot_W @ self.pull.unit_direction_B()
