"""The person's pull, and unstable physics reported rather than ignored."""

import numpy as np
import pytest

from handover_gym.objects import ObjectSpec
from handover_gym.scenarios import PerturbationEvent
from handover_gym.session import GraspSession
from handover_gym.person import GRIP_DEMAND_FRACTION, Person
from handover_gym.world import PhysicsInstability


def _person_force_N(world):
    return np.linalg.norm(world.data.actuator_force[world.person_actuator_id])


@pytest.mark.parametrize("version", [1, 2])
def test_pull_grips_the_object_and_pulls_harder_when_not_released(version):
    pull = PerturbationEvent("pull", start=0.2, duration=0.5, magnitude=4.0, lead=0.0, grip_capacity=20.0)
    cube_session = GraspSession(ObjectSpec(shape="cube"), version=version)
    cube_session.reset(np.random.default_rng(0), [pull])
    world = cube_session.world
    cube_session.run(0.1)
    assert world.data.eq_active[world.person_grip_eq_id] == 0
    cube_session.run(0.6)  # t = 0.7 s: end of the ramp
    assert world.data.eq_active[world.person_grip_eq_id] == 1
    if version == 1:  # a spring toward a set-point: the compliant fingers yield a little
        assert 1.0 < _person_force_N(world) <= 4.0 + 1e-9
    else:  # the v2 arm regulates the force it applies (PersonV2): the magnitude, within 1 %
        assert _person_force_N(world) == pytest.approx(4.0, rel=0.01)
    # a tug of war: nobody releases, the person pulls harder (never beyond what the grip holds:
    # 0.9 x 20 N / sqrt 3 per axis) and the fingers are drawn out with the object until it slips
    peak = 0.0
    for _ in range(300):
        cube_session.step()
        peak = max(peak, _person_force_N(world))
    assert 1.25 * pull.magnitude < peak <= GRIP_DEMAND_FRACTION * pull.grip_capacity + 1e-9
    assert world.object_pos_B()[1] < cube_session.settled_object_pos_B[1] - 0.03
    assert cube_session.person.holding  # the person has the object


def test_released_object_goes_with_the_person(cube_session):
    cube_session.reset(np.random.default_rng(0), [PerturbationEvent("pull", 0.1, 0.5, 4.0)])
    cube_session.run(0.5)
    world = cube_session.world
    effort = cube_session.effort
    effort.gain, effort.feedforward, effort.posture_stiffness = 0.0, False, 0.0  # let go: zero torque
    cube_session.run(1.0)
    effort.gain, effort.feedforward, effort.posture_stiffness = 0.3, True, 0.6
    assert cube_session.world.object_pos_B()[1] < cube_session.settled_object_pos_B[1] - 0.01
    assert world.object_pos_B()[2] > cube_session.settled_object_pos_B[2] - 0.02  # held up, not dropped


def test_nan_state_raises_physics_instability(cube_session):
    cube_session.reset(np.random.default_rng(0), [])
    cube_session.world.data.qvel[cube_session.world.object_dof_adr] = np.nan
    with pytest.raises(PhysicsInstability, match="BADQVEL|non-finite"):
        cube_session.step()


def test_exploding_force_raises_physics_instability(cube_session):
    cube_session.reset(np.random.default_rng(0), [])
    world = cube_session.world
    world.data.xfrc_applied[world.object_body_id, :3] = 1e30
    with pytest.raises(PhysicsInstability) as err:
        world.step(10)
    assert "t=" in err.value.reason


def test_pushes_at_the_same_time_add_their_wrenches(cube_session):
    cube_session.reset(np.random.default_rng(0), [])
    world = cube_session.world
    push, lateral, twist = (PerturbationEvent(kind, start=0.0, duration=1.0, magnitude=magnitude)
                            for kind, magnitude in (("push", 2.0), ("lateral_left", 1.5), ("rotate_cw", 0.05)))

    def wrench_W(events):
        person = Person(world, events)
        person.reset()
        person.apply(0.5)  # mid-event, the object where it was at the onset: each near its magnitude
        return world.object_wrench_W.copy()

    alone = [wrench_W([event]) for event in (push, lateral, twist)]
    np.testing.assert_allclose([np.linalg.norm(w) for w in alone], [2.0, 1.5, 0.05], rtol=0.01)  # the damping
    assert not alone[0][3:].any() and not alone[2][:3].any()  # a force, a torque
    np.testing.assert_array_equal(wrench_W([push, lateral, twist]), alone[0] + alone[1] + alone[2])
    assert not wrench_W([]).any()
