"""The shipped settled grasps (issue 25 item 2, ``handover_gym.shipped_grasps``): current, the same
as grasps settled anew, used from the first reset, and used only for the world they were settled in."""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import handover_gym  # noqa: F401  (registers the environments)
from handover_gym import grasp
from handover_gym.cache import OBJECTS_KEPT
from handover_gym.grasp import GraspBank, GraspParams
from handover_gym.objects import ObjectSpec
from handover_gym.person import Person, PersonV2
from handover_gym.session import GraspSession
from handover_gym.shipped_grasps import GRASPS_PER_OBJECT, grasp_key, shipped
from eval.ship_grasps import shipped_worlds
from test_world_versions import OBSERVATION_ATOL, play

V1_OBJECT = ObjectSpec("prism", 0.045, 0.05, 0.8)  # v1's sampler
V2_OBJECT = ObjectSpec("cylinder", 0.055, 0.12, 1.0)  # v2's sampler
HOLDOUT_OBJECT = ObjectSpec("bar", 0.05, 0.08, 0.8)  # the holdout-objects suite only


def session_of(person_model, obj):
    return GraspSession(obj, force_source="oracle", person_model=person_model)


def test_the_file_holds_every_world_the_samplers_and_suites_draw_as_the_code_builds_it_now():
    """A changed constant of the hand, object, person or closing changes the worlds' keys: the file
    is then stale and this fails (rebuild: ``python -m handover_gym.shipped_grasps``)."""
    worlds = shipped_worlds()
    assert {(Person, V1_OBJECT), (PersonV2, V2_OBJECT), (PersonV2, HOLDOUT_OBJECT)} <= set(worlds)
    missing = [(p.__name__, obj) for p, obj in worlds
               if grasp_key((s := session_of(p, obj)).world, s.grasp_params, s.servo) not in shipped()]
    assert missing == []
    assert len(shipped()) == len(worlds)


@pytest.mark.parametrize("person_model, obj", [(Person, V1_OBJECT), (PersonV2, V2_OBJECT), (PersonV2, HOLDOUT_OBJECT)])
def test_shipped_grasps_match_grasps_settled_anew_within_the_pins_tolerance(person_model, obj):
    """Episodes from the shipped grasps and from grasps settled anew (the env's, one grasp drawn per
    seed): the observations agree within the tolerance of the portable pins (on the machine that
    wrote the file, bit for bit)."""
    session = session_of(person_model, obj)
    assert len(shipped().get(session.world, GraspParams(), session.servo)) == GRASPS_PER_OBJECT
    version = 1 if person_model is Person else 2
    with_file = gym.make(f"handover_gym/ShadowHandover-v{version}", object=obj).unwrapped
    settled = gym.make(f"handover_gym/ShadowHandover-v{version}", object=obj).unwrapped
    settled._bank = GraspBank(with_file._bank.size, objects_kept=OBJECTS_KEPT)  # no shipped grasps
    drawn = set()
    for seed in range(8):
        a, b = play(with_file, seed, release_at_s=0.5), play(settled, seed, release_at_s=0.5)
        np.testing.assert_allclose(a[0], b[0], rtol=0, atol=OBSERVATION_ATOL)
        drawn.add(with_file._session.world.get_state().tobytes())
    assert len(drawn) > 1  # the seeds drew more than one grasp


def test_a_shipped_objects_first_reset_settles_nothing_and_another_object_settles_at_first_use(monkeypatch):
    closed = []
    real_close = grasp.close_grasp
    monkeypatch.setattr(grasp, "close_grasp", lambda *args, **kwargs: closed.append(1) or real_close(*args, **kwargs))
    env = gym.make("handover_gym/ShadowHandover-v2")
    for seed in range(20):
        env.reset(seed=seed)
    assert closed == []
    env.reset(options={"scenario": {"object": {"shape": "cube", "size": 0.052, "mass": 0.07, "friction": 0.9},
                                    "events": [], "duration": 1.0}})
    assert len(closed) == env.unwrapped._bank.size


def test_a_bank_larger_than_the_file_settles_only_the_grasps_beyond_it():
    session = session_of(PersonV2, V2_OBJECT)
    rng = np.random.default_rng(0)
    larger = GraspBank(GRASPS_PER_OBJECT + 2, shipped=shipped())
    larger.draw(session.world, session.servo, rng)
    settled = GraspBank(GRASPS_PER_OBJECT + 2)
    settled.draw(session.world, session.servo, rng)
    (mixed,), (fresh,) = larger._grasps.values(), settled._grasps.values()
    assert len(mixed) == GRASPS_PER_OBJECT + 2
    from_file = shipped().get(session.world, GraspParams(), session.servo)
    assert [g.state.tobytes() for g in mixed[:GRASPS_PER_OBJECT]] == [g.state.tobytes() for g in from_file]
    # the rest settled exactly as a bank without the file settles them
    assert [g.state.tobytes() for g in mixed[GRASPS_PER_OBJECT:]] == [g.state.tobytes() for g in fresh[GRASPS_PER_OBJECT:]]


def test_the_key_names_the_world_and_the_closing_and_ignores_what_episodes_change():
    session = session_of(PersonV2, V2_OBJECT)
    world, servo, params = session.world, session.servo, GraspParams()
    key = grasp_key(world, params, servo)
    assert key in shipped()
    assert grasp_key(world, dataclasses.replace(params, closing_force_N=1.515), servo) != key
    assert grasp_key(session_of(Person, V2_OBJECT).world, params, servo) != key  # v1's person arm
    # what an episode changes (the finger actuators' mode, the person's grip and arm force) changes nothing
    grasp.set_torque_mode(world)
    world.set_grip_capacity(7.0)
    world.set_person_force_limit(5.0)
    assert grasp_key(world, params, servo) == key
    world.model.geom_friction[world.object_geom_id, 0] *= 1.01  # the object's friction, 1 %
    assert grasp_key(world, params, servo) != key
    assert shipped().get(world, params, servo) == []
