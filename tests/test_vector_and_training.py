"""Vectorised environments (training itself: tests/test_train.py)."""

import gymnasium as gym
import numpy as np
import pytest

import handover_gym  # noqa: F401

ENV_ID = "handover_gym/ShadowHandover-v0"


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_make_vec_runs(mode):
    envs = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode=mode)
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (2, 31)
    for _ in range(50):
        obs, rewards, terminated, truncated, infos = envs.step(np.zeros(2, dtype=np.int64))
    assert np.isfinite(obs).all()
    envs.close()

