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

import json
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from handover_gym.objects import ObjectSpec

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


# ---- the scenario spec (public, JSON-serialisable) ----------------------------------------------

# Allowed ranges of every field (units as in the module docstring).  Wide enough for any
# experiment a researcher would script; narrow enough that the physics stays meaningful.
EVENT_START_RANGE_S = (0.0, 30.0)
EVENT_DURATION_RANGE_S = (0.05, 10.0)
FORCE_MAGNITUDE_RANGE_N = (0.0, 10.0)  # 10 N pushes an 80 g object with 13 g
TORQUE_MAGNITUDE_RANGE_NM = (0.0, 0.3)
PULL_MAGNITUDE_RANGE_N = (0.5, 20.0)  # up to the person's force limit
SCENARIO_DURATION_RANGE_S = (0.5, 30.0)
NOISE_SCALE_RANGE = (0.0, 20.0)
DRIFT_SCALE_RANGE = (0.0, 20.0)
EVENT_KEYS = ("type", "start", "duration", "magnitude", "direction")
SCENARIO_KEYS = ("object", "events", "sensor", "duration")
OBJECT_KEYS = ("shape", "size", "mass", "friction")
SENSOR_KEYS = ("noise_scale", "drift_scale")


def _check_keys(where: str, data, allowed: tuple[str, ...], required: tuple[str, ...] = ()) -> None:
    if not isinstance(data, dict):
        raise ValueError(f"{where} must be a JSON object, got {type(data).__name__}")
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; allowed keys are {list(allowed)}")
    missing = [k for k in required if k not in data]
    if missing:
        raise ValueError(f"{where}: missing key(s) {missing}")


def _check_number(key: str, value, lo: float, hi: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not lo <= float(value) <= hi:
        raise ValueError(f"{key} must be a number in [{lo}, {hi}], got {value!r}")
    return float(value)


def event_magnitude_range(event_type: str) -> tuple[float, float]:
    if event_type == "pull":
        return PULL_MAGNITUDE_RANGE_N
    return TORQUE_MAGNITUDE_RANGE_NM if event_type in TORQUE_EVENTS else FORCE_MAGNITUDE_RANGE_N


def event_from_dict(data: dict, where: str = "event") -> PerturbationEvent:
    _check_keys(where, data, EVENT_KEYS, required=("type", "start", "duration", "magnitude"))
    if data["type"] not in EVENT_TYPES:
        raise ValueError(f"{where}.type must be one of {list(EVENT_TYPES)}, got {data['type']!r}")
    direction = data.get("direction")
    if direction is not None:
        if (not isinstance(direction, (list, tuple)) or len(direction) != 3
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in direction)):
            raise ValueError(f"{where}.direction must be null or a list of 3 numbers, got {direction!r}")
        direction = tuple(float(v) for v in direction)
    lo, hi = event_magnitude_range(data["type"])
    return PerturbationEvent(
        type=data["type"],
        start=_check_number(f"{where}.start", data["start"], *EVENT_START_RANGE_S),
        duration=_check_number(f"{where}.duration", data["duration"], *EVENT_DURATION_RANGE_S),
        magnitude=_check_number(f"{where}.magnitude", data["magnitude"], lo, hi),
        direction=direction,
    )


def event_to_dict(event: PerturbationEvent) -> dict:
    return {"type": event.type, "start": event.start, "duration": event.duration, "magnitude": event.magnitude,
            "direction": None if event.direction is None else list(event.direction)}


@dataclass(frozen=True)
class SensorSpec:
    """Multipliers of the BioTac's white noise and drift (1 = the default sensor)."""

    noise_scale: float = 1.0
    drift_scale: float = 1.0

    def __post_init__(self) -> None:
        _check_number("sensor.noise_scale", self.noise_scale, *NOISE_SCALE_RANGE)
        _check_number("sensor.drift_scale", self.drift_scale, *DRIFT_SCALE_RANGE)


@dataclass(frozen=True)
class Scenario:
    """One episode's script: the object, the person's events, the sensor and the episode length (s).

    At most one pull, and it is the last event (the person takes the object at the end, as in the
    paper's protocol); non-pull events may overlap each other but not the pull.
    """

    object: "ObjectSpec"
    events: tuple[PerturbationEvent, ...]
    sensor: SensorSpec = SensorSpec()
    duration: float = 4.0

    def __post_init__(self) -> None:
        _check_number("duration", self.duration, *SCENARIO_DURATION_RANGE_S)
        pulls = [e for e in self.events if e.is_pull]
        if len(pulls) > 1:
            raise ValueError(f"events: at most one pull is allowed, got {len(pulls)}")
        for k, e in enumerate(self.events):
            if e.start >= self.duration:
                raise ValueError(f"events[{k}].start must be before duration ({self.duration} s), got {e.start}")
            if pulls and not e.is_pull and e.end > pulls[0].start:
                raise ValueError(f"events[{k}] ({e.type}) must end before the pull starts at {pulls[0].start} s")

    @property
    def pull(self) -> PerturbationEvent | None:
        return next((e for e in self.events if e.is_pull), None)

    def to_dict(self) -> dict:
        return {"object": self.object.to_dict(), "events": [event_to_dict(e) for e in self.events],
                "sensor": {"noise_scale": self.sensor.noise_scale, "drift_scale": self.sensor.drift_scale},
                "duration": self.duration}

    @classmethod
    def from_dict(cls, data: dict) -> "Scenario":
        from handover_gym.objects import ObjectSpec

        _check_keys("scenario", data, SCENARIO_KEYS, required=("object", "events"))
        _check_keys("object", data["object"], OBJECT_KEYS, required=("shape",))
        if not isinstance(data["events"], list):
            raise ValueError(f"events must be a list, got {type(data['events']).__name__}")
        sensor = data.get("sensor", {})
        _check_keys("sensor", sensor, SENSOR_KEYS)
        return cls(
            object=ObjectSpec(**data["object"]),
            events=tuple(event_from_dict(e, f"events[{k}]") for k, e in enumerate(data["events"])),
            sensor=SensorSpec(**sensor),
            duration=_check_number("duration", data.get("duration", 4.0), *SCENARIO_DURATION_RANGE_S),
        )

    def to_json(self) -> str:
        return json.dumps(self.to_dict())

    @classmethod
    def from_json(cls, text: str) -> "Scenario":
        return cls.from_dict(json.loads(text))


# ---- the paper's protocol and the training distribution -----------------------------------------

PAPER_PROTOCOL_EVENTS = ("rotate_cw", "rotate_ccw", "lateral", "push")  # paper Sec. III-B
PAPER_TRIALS_PER_EVENT = 5  # paper Sec. III-B: "five times for each perturbing force"
PATIENCE_S = 2.0  # a person waits this long for the hand to let go before it counts as missed


def paper_protocol(seed: int = 0) -> list[Scenario]:
    """The paper's handover experiment (Sec. III-B): rotate cw, rotate ccw, lateral and push, five
    trials each, every trial followed by a pull that should end in a handover — 20 scenarios.

    Where the paper is silent: the objects cycle through cube, cylinder and prism (trial k uses
    shape k mod 3); lateral trials alternate left and right; the perturbation starts at 0.5-0.8 s,
    lasts 0.6-1.0 s at 2 N (0.05 N·m for rotations) ± 20 %, and the pull (4 N over 1 s) starts
    0.5-1.0 s after it ends.  The draws come from ``numpy.random.default_rng(seed)``.
    """
    from handover_gym.objects import PAPER_SHAPES, ObjectSpec

    rng = np.random.default_rng(seed)
    scenarios = []
    for name in PAPER_PROTOCOL_EVENTS:
        for trial in range(PAPER_TRIALS_PER_EVENT):
            event_type = ("lateral_left", "lateral_right")[trial % 2] if name == "lateral" else name
            nominal = 0.05 if event_type in TORQUE_EVENTS else 2.0
            start = float(rng.uniform(0.5, 0.8))
            duration = float(rng.uniform(0.6, 1.0))
            event = PerturbationEvent(event_type, round(start, 3), round(duration, 3),
                                      round(nominal * float(rng.uniform(0.8, 1.2)), 4))
            pull = PerturbationEvent("pull", round(event.end + float(rng.uniform(0.5, 1.0)), 3), 1.0, 4.0)
            scenarios.append(Scenario(ObjectSpec(PAPER_SHAPES[trial % 3]), (event, pull),
                                      duration=round(pull.start + PATIENCE_S + 0.5, 3)))
    return scenarios


@dataclass(frozen=True)
class SamplerRanges:
    """The training distribution of ``sample`` (uniform draws unless noted)."""

    shapes: tuple[str, ...] = ("cube", "cylinder", "prism")
    sizes_m: tuple[float, ...] = (0.045, 0.05, 0.055)  # a few sizes, so settled grasps can be banked
    masses_kg: tuple[float, ...] = (0.05, 0.08, 0.12)
    frictions: tuple[float, ...] = (0.8, 1.0)
    max_events: int = 3
    force_N: tuple[float, float] = (0.5, 3.0)
    torque_Nm: tuple[float, float] = (0.01, 0.08)
    event_duration_s: tuple[float, float] = (0.3, 1.2)
    gap_s: tuple[float, float] = (0.2, 0.8)  # quiet time before each event
    direction_jitter: float = 0.2  # added to the unit direction, per axis, uniform
    pull_probability: float = 0.7
    pull_N: tuple[float, float] = (2.0, 6.0)
    pull_duration_s: tuple[float, float] = (0.6, 1.5)
    noise_scale: tuple[float, float] = (1.0, 1.0)

    def __post_init__(self) -> None:
        if not 0.0 <= self.pull_probability <= 1.0:
            raise ValueError(f"pull_probability must be in [0, 1], got {self.pull_probability}")
        if self.max_events < 0:
            raise ValueError(f"max_events must be >= 0, got {self.max_events}")


def sample(rng: np.random.Generator, ranges: SamplerRanges = SamplerRanges()) -> Scenario:
    """Draw a training scenario: an object, 0..max_events non-pull events one after another (random
    type, magnitude, duration, gap and direction jitter), then with ``pull_probability`` a pull
    (otherwise none: the right behaviour is then to keep holding)."""
    from handover_gym.objects import ObjectSpec

    obj = ObjectSpec(shape=str(rng.choice(ranges.shapes)), size=float(rng.choice(ranges.sizes_m)),
                     mass=float(rng.choice(ranges.masses_kg)), friction=float(rng.choice(ranges.frictions)))
    t = 0.3  # the grasp has just settled
    events = []
    for _ in range(int(rng.integers(0, ranges.max_events + 1))):
        event_type = str(rng.choice(NON_PULL_EVENTS))
        lo, hi = ranges.torque_Nm if event_type in TORQUE_EVENTS else ranges.force_N
        direction = np.asarray(DEFAULT_DIRECTION_B[event_type]) + rng.uniform(-1, 1, 3) * ranges.direction_jitter
        start = t + float(rng.uniform(*ranges.gap_s))
        duration = float(rng.uniform(*ranges.event_duration_s))
        events.append(PerturbationEvent(event_type, round(start, 3), round(duration, 3),
                                        round(float(rng.uniform(lo, hi)), 4),
                                        tuple(round(float(v), 4) for v in direction)))
        t = events[-1].end
    if rng.uniform() < ranges.pull_probability:
        pull = PerturbationEvent("pull", round(t + float(rng.uniform(*ranges.gap_s)), 3),
                                 round(float(rng.uniform(*ranges.pull_duration_s)), 3),
                                 round(float(rng.uniform(*ranges.pull_N)), 3))
        events.append(pull)
        duration = pull.start + PATIENCE_S + 0.5
    else:
        duration = t + 1.0
    noise = round(float(rng.uniform(*ranges.noise_scale)), 3)
    return Scenario(obj, tuple(events), SensorSpec(noise_scale=noise), round(duration, 3))
