"""``handover_gym.vector.BatchedVectorEnv`` as a Stable-Baselines3 ``VecEnv``.

SB3 expects lists of per-env infos, ``dones`` = terminated or truncated, and at an episode's end
the info keys ``terminal_observation`` and ``TimeLimit.truncated`` (for bootstrapping a truncated
episode); the batched env resets finished envs in the same step, as SB3 does.  Episode returns and
lengths for SB3's logger come from wrapping this in ``VecMonitor``.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from handover_gym.vector import BatchedVectorEnv


def _make_wrapped_env(env_id: str, wrapper_paths: Sequence[str], env_kwargs: dict) -> gym.Env:
    """``gym.make(env_id, **env_kwargs)`` wrapped in the classes named by ``wrapper_paths`` (dotted
    paths, innermost first, imported in the worker process), without the passive env checker."""
    env = gym.make(env_id, disable_env_checker=True, **env_kwargs)
    for path in wrapper_paths:
        module, _, name = path.rpartition(".")
        env = getattr(__import__(module, fromlist=[name]), name)(env)
    return env


class BatchedSB3VecEnv(VecEnv):
    """``num_envs`` copies of ``env_id`` (each wrapped in ``wrapper_paths``' classes, innermost first) on
    ``num_workers`` processes, each stepping a block of them."""

    def __init__(self, env_id: str, num_envs: int, num_workers: int | None = None, env_kwargs: dict | None = None,
                 wrapper_paths: Sequence[str] = ()):
        factory = partial(_make_wrapped_env, env_id, tuple(wrapper_paths), dict(env_kwargs or {}))
        self.batched = BatchedVectorEnv([factory] * num_envs, num_workers)
        super().__init__(num_envs, self.batched.single_observation_space, self.batched.single_action_space)
        self._actions: np.ndarray | None = None

    def reset(self):
        self.reset_infos = self.batched.reset_each(self._seeds, self._options)
        self._reset_seeds()
        self._reset_options()
        return self.batched.observations

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self.num_envs)

    def step_wait(self):
        obs, rewards, terminated, truncated, batch_infos = self.batched.step(self._actions)
        infos: list[dict] = [{} for _ in range(self.num_envs)]
        if "final_info" in batch_infos:
            for i in np.flatnonzero(batch_infos["_final_info"]):
                info = _unbatch(batch_infos["final_info"], int(i))
                info["terminal_observation"] = batch_infos["final_obs"][i]
                info["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
                infos[i] = info
        return obs, rewards.astype(np.float32), terminated | truncated, infos

    def close(self) -> None:
        self.batched.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list:
        values = self.batched.get_attr(attr_name)
        return [values[i] for i in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value, indices: VecEnvIndices = None) -> None:
        if indices is not None:
            raise ValueError("set_attr: the batched env sets an attribute on every env (indices must be None)")
        self.batched.set_attr(attr_name, value)

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs) -> list:
        results = self.batched.call(method_name, *method_args, **method_kwargs)
        return [results[i] for i in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices: VecEnvIndices = None) -> Sequence[bool]:
        return [False for _ in self._get_indices(indices)]  # the workers' envs come from gym.make only


def _unbatch(batched_info: dict, i: int) -> dict:
    """Env ``i``'s entries of a Gymnasium batched info dict (``key`` with mask ``_key``)."""
    out = {}
    for key, value in batched_info.items():
        if key.startswith("_"):
            continue
        if isinstance(value, dict):
            out[key] = _unbatch(value, i)
        elif batched_info.get(f"_{key}", np.ones(i + 1, bool))[i]:
            out[key] = value[i]
    return out
