"""The person's perturbation events and their force / motion profiles.

An event is plain data: its type, onset ``start`` (s), ``duration`` (s), ``magnitude`` (N for
forces, N·m for torques) and an optional ``direction`` (a 3-vector in the palm frame ``B``; ``None``
means the type's own direction below).  This module knows nothing of the physics: ``person``
turns events into forces and motions on the object.

Directions in the palm frame ``B`` (``-y`` points out of the palm, ``z`` along the fingers):

==============  ===================  =====================================================
type            default direction    meaning
==============  ===================  =====================================================
push            ``+y``               pushed towards the palm
pull            ``-y``               grasped by the person and drawn out of the palm
lateral_left    ``+x``               pushed towards the thumb side
lateral_right   ``-x``               pushed towards the little-finger side
up              ``+z``               pushed along the fingers
down            ``-z``               pushed towards the wrist
rotate_cw       torque about ``+y``  clockwise as seen by the person facing the palm
rotate_ccw      torque about ``-y``  counter-clockwise as seen by the person
==============  ===================  =====================================================

Profiles are minimum-jerk (Flash & Hogan 1985), the smooth ramp of human reaching: a non-pull
event ramps up over the first third of its duration, holds, and ramps down over the last third; a
pull ramps up to ``magnitude`` over its duration and then, if the object has not been released,
keeps pulling harder (a tug of war) at the same rate up to the person's force limit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FORCE_EVENTS = ("push", "lateral_left", "lateral_right", "up", "down")
TORQUE_EVENTS = ("rotate_cw", "rotate_ccw")
NON_PULL_EVENTS = FORCE_EVENTS + TORQUE_EVENTS
EVENT_TYPES = NON_PULL_EVENTS + ("pull",)

DEFAULT_DIRECTION_B = {
    "push": (0.0, 1.0, 0.0),
    "pull": (0.0, -1.0, 0.0),
    "lateral_left": (1.0, 0.0, 0.0),
    "lateral_right": (-1.0, 0.0, 0.0),
    "up": (0.0, 0.0, 1.0),
    "down": (0.0, 0.0, -1.0),
    "rotate_cw": (0.0, 1.0, 0.0),
    "rotate_ccw": (0.0, -1.0, 0.0),
}

# Fraction of a non-pull event's duration spent ramping up (and, at its end, down).
RAMP_FRACTION = 1.0 / 3.0


def min_jerk(s: float) -> float:
    """Minimum-jerk position profile 10 s^3 - 15 s^4 + 6 s^5 on s in [0, 1], clipped outside.

    Plain float arithmetic: it runs once per event per sensor sample, where numpy's scalar
    overhead would cost more than the polynomial."""
    s = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


@dataclass(frozen=True)
class PerturbationEvent:
    """One action of the person on the object (units: s, N or N·m, palm-frame direction)."""

    type: str
    start: float
    duration: float
    magnitude: float
    direction: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        if self.type not in EVENT_TYPES:
            raise ValueError(f"event.type must be one of {EVENT_TYPES}, got {self.type!r}")
        if not self.start >= 0.0:
            raise ValueError(f"event.start must be >= 0 s, got {self.start!r}")
        if not self.duration > 0.0:
            raise ValueError(f"event.duration must be > 0 s, got {self.duration!r}")
        if not self.magnitude >= 0.0:
            raise ValueError(f"event.magnitude must be >= 0, got {self.magnitude!r}")
        if self.direction is not None:
            d = np.asarray(self.direction, dtype=float)
            if d.shape != (3,) or not np.isfinite(d).all() or np.linalg.norm(d) < 1e-9:
                raise ValueError(f"event.direction must be null or a non-zero 3-vector, got {self.direction!r}")

    @property
    def is_pull(self) -> bool:
        return self.type == "pull"

    @property
    def is_torque(self) -> bool:
        return self.type in TORQUE_EVENTS

    @property
    def end(self) -> float:
        return self.start + self.duration

    def unit_direction_B(self) -> np.ndarray:
        d = np.asarray(self.direction if self.direction is not None else DEFAULT_DIRECTION_B[self.type], float)
        return d / np.linalg.norm(d)

    def level(self, t: float) -> float:
        """Magnitude of the event at time ``t`` (N or N·m); for a pull, the demanded pull force."""
        if t <= self.start:
            return 0.0
        if self.is_pull:
            s = (t - self.start) / self.duration
            # Ramp to the magnitude, then a tug of war: keep pulling harder at the same mean rate.
            return self.magnitude * (min_jerk(s) + max(0.0, s - 1.0))
        ramp = RAMP_FRACTION * self.duration
        up = min_jerk((t - self.start) / ramp)
        down = min_jerk((self.end - t) / ramp)
        return self.magnitude * min(up, down)
