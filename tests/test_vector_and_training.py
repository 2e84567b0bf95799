"""Vectorised environments and a PPO smoke run."""

import gymnasium as gym
import numpy as np
import pytest

import handover_gym  # noqa: F401

ENV_ID = "handover_gym/ShadowHandover-v1"


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_make_vec_runs(mode):
    envs = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode=mode)
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (2, 31)
    for _ in range(50):
        obs, rewards, terminated, truncated, infos = envs.step(np.zeros(2, dtype=np.int64))
    assert np.isfinite(obs).all()
    envs.close()


def test_subproc_vec_env_and_ppo_smoke():
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    # "module:id" makes each worker process import handover_gym, which registers the env
    vec = make_vec_env(f"handover_gym:{ENV_ID}", n_envs=2, seed=0, vec_env_cls=SubprocVecEnv)
    model = PPO("MlpPolicy", vec, n_steps=512, batch_size=256, n_epochs=2, seed=0, device="cpu", verbose=0)
    model.learn(total_timesteps=2048)
    assert model.num_timesteps >= 2048
    obs = vec.reset()
    actions, _ = model.predict(obs, deterministic=True)
    assert actions.shape == (2,) and set(np.unique(actions)) <= {0, 1}
    vec.close()
