"""Vectorised environments: each sub-env is the single env with its own seed (training: tests/test_train.py)."""

import gymnasium as gym
import numpy as np
import pytest

import handover_gym  # noqa: F401

ENV_ID = "handover_gym/ShadowHandover-v1"
STEPS = 40  # 0.4 s: well inside the shortest sampled episode, so no sub-env autoresets


def _single_env_trajectory(seed: int) -> tuple[np.ndarray, np.ndarray]:
    env = gym.make(ENV_ID)
    obs, _ = env.reset(seed=seed)
    observations, rewards = [obs], []
    for _ in range(STEPS):
        obs, reward, terminated, truncated, _ = env.step(0)
        assert not (terminated or truncated)
        observations.append(obs)
        rewards.append(reward)
    env.close()
    return np.array(observations), np.array(rewards)


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_vector_env_sub_envs_are_the_single_envs_with_seeds_s_and_s_plus_1(mode):
    seed = 7
    envs = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode=mode)
    obs, _ = envs.reset(seed=seed)
    observations, rewards = [obs], []
    for _ in range(STEPS):
        obs, reward, terminated, truncated, _ = envs.step(np.zeros(2, dtype=np.int64))
        assert not (terminated.any() or truncated.any())
        observations.append(obs)
        rewards.append(reward)
    envs.close()
    observations, rewards = np.array(observations), np.array(rewards)
    assert not np.array_equal(observations[:, 0], observations[:, 1])  # two different episodes
    for k in range(2):
        single_obs, single_rewards = _single_env_trajectory(seed + k)
        np.testing.assert_array_equal(observations[:, k], single_obs)
        np.testing.assert_array_equal(rewards[:, k], single_rewards)
