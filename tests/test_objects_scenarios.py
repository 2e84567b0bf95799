"""Object and event specs: validation that names the key, and the minimum-jerk profiles."""

import pytest

from handover_gym.objects import ObjectSpec
from handover_gym.scenarios import PerturbationEvent, min_jerk


@pytest.mark.parametrize(
    "kwargs, key",
    [({"shape": "torus"}, "object.shape"), ({"size": 0.2}, "object.size"), ({"mass": -1.0}, "object.mass"),
     ({"friction": 3.0}, "object.friction"), ({"size": "big"}, "object.size")],
)
def test_bad_object_is_rejected_naming_the_key_and_the_allowed_values(kwargs, key):
    with pytest.raises(ValueError, match=key) as err:
        ObjectSpec(**kwargs)
    assert "must be" in str(err.value)


@pytest.mark.parametrize(
    "kwargs, key",
    [({"type": "shake"}, "event.type"), ({"start": -1.0}, "event.start"), ({"duration": 0.0}, "event.duration"),
     ({"magnitude": -2.0}, "event.magnitude"), ({"direction": (0, 0, 0)}, "event.direction")],
)
def test_bad_event_is_rejected_naming_the_key(kwargs, key):
    base = {"type": "push", "start": 0.1, "duration": 0.5, "magnitude": 1.0}
    with pytest.raises(ValueError, match=key):
        PerturbationEvent(**(base | kwargs))


def test_min_jerk_profile_endpoints_and_midpoint():
    assert min_jerk(-0.5) == 0.0
    assert min_jerk(0.0) == 0.0
    assert min_jerk(0.5) == pytest.approx(0.5)
    assert min_jerk(1.0) == pytest.approx(1.0)
    assert min_jerk(3.0) == pytest.approx(1.0)


def test_push_profile_ramps_holds_and_ends():
    e = PerturbationEvent("push", start=1.0, duration=0.9, magnitude=2.0)
    assert e.level(0.99) == 0.0
    assert 0.0 < e.level(1.1) < 2.0
    assert e.level(1.45) == pytest.approx(2.0)
    assert e.level(1.9) == pytest.approx(0.0, abs=1e-12)


def test_pull_ramps_to_magnitude_then_keeps_pulling_harder():
    e = PerturbationEvent("pull", start=1.0, duration=1.0, magnitude=4.0, lead=0.2)
    assert e.level(1.2) == 0.0  # the grip closes at the onset, the pull starts after the lead
    assert e.level(2.2) == pytest.approx(4.0)
    assert e.level(2.7) == pytest.approx(6.0)
    assert e.grip_capacity_at(1.0) == 0.0 and e.grip_capacity_at(1.0 + e.grip_time) == e.grip_capacity
    assert e.unit_direction_B().tolist() == [0.0, -1.0, 0.0]
