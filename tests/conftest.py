import numpy as np
import pytest

from handover_gym.objects import ObjectSpec
from handover_gym.session import GraspSession
from handover_gym.world import World


@pytest.fixture(scope="module")
def cube_world() -> World:
    return World(ObjectSpec(shape="cube"))


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)


@pytest.fixture(scope="module")
def cube_session() -> GraspSession:
    return GraspSession(ObjectSpec(shape="cube"))
