"""The scripted grasp: a tripod on every shape, randomised per episode, reproducible per seed."""

import numpy as np
import pytest

from handover_gym.grasp import close_grasp
from handover_gym.objects import SHAPES, ObjectSpec
from handover_gym.world import World


@pytest.mark.parametrize("shape", SHAPES)
def test_grasp_closes_a_tripod_and_holds_under_gravity(shape):
    world = World(ObjectSpec(shape=shape))
    for seed in range(2):
        result = close_grasp(world, np.random.default_rng(seed))
        assert result.in_contact.all(), f"{shape} seed {seed}: a BioTac is not touching"
        forces = np.linalg.norm(world.contact_forces_B(), axis=1)
        assert (forces > 0.2).all() and (forces < 6.0).all()
        # the fixture has let go: the fingers alone carry the object's weight
        assert world.data.eq_active[world.fixture_eq_id] == 0
        total_B = world.contact_forces_B().sum(axis=0)
        weight_N = 0.08 * 9.81
        assert total_B[2] == pytest.approx(weight_N, abs=0.1)


def test_each_episode_grasp_differs_and_a_seed_repeats_bit_for_bit(cube_world):
    close_grasp(cube_world, np.random.default_rng(3))
    first = cube_world.contact_forces_B().copy(), cube_world.data.qpos.copy()
    close_grasp(cube_world, np.random.default_rng(4))
    other = cube_world.contact_forces_B().copy()
    close_grasp(cube_world, np.random.default_rng(3))
    again = cube_world.contact_forces_B().copy(), cube_world.data.qpos.copy()
    assert not np.allclose(first[0], other, atol=1e-3)
    np.testing.assert_array_equal(first[0], again[0])
    np.testing.assert_array_equal(first[1], again[1])
