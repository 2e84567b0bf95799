"""``handover_gym.replay_env.ReplayVectorEnv`` as a Stable-Baselines3 ``VecEnv``: many envs over
recorded episodes, stepped as one numpy program (issue 23).

As ``train.vec_env``: ``dones`` = terminated or truncated, the finished envs reset in the same
step, and their infos carry ``terminal_observation`` and ``TimeLimit.truncated``; the other envs'
infos are empty (the recorded ground truth is not an observation).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from handover_gym.replay import Dataset
from handover_gym.replay_env import ReplayVectorEnv


class ReplaySB3VecEnv(VecEnv):
    """``num_envs`` envs over ``dataset`` (a ``replay.Dataset`` or its file)."""

    def __init__(self, dataset: Dataset | str | Path, num_envs: int, observation: str = "features", window: int = 5,
                 seed: int | None = None):
        self.replay = ReplayVectorEnv(dataset, num_envs, observation, window, seed)
        super().__init__(num_envs, self.replay.single_observation_space, self.replay.single_action_space)
        self._actions: np.ndarray | None = None

    def reset(self):
        seed = self._seeds[0] if self._seeds and self._seeds[0] is not None else None
        self._reset_seeds()
        self._reset_options()
        return self.replay.reset(seed)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self.num_envs)

    def step_wait(self):
        obs, rewards, terminated, truncated, final_obs = self.replay.step(self._actions)
        infos: list[dict] = [{} for _ in range(self.num_envs)]
        for j, i in enumerate(np.flatnonzero(terminated | truncated)):
            infos[i] = {"terminal_observation": final_obs[j], "TimeLimit.truncated": bool(truncated[i])}
        return obs, rewards.astype(np.float32), terminated | truncated, infos

    def close(self) -> None:
        """Nothing to close: no process, no file held."""

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list:
        return [getattr(self.replay, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value, indices: VecEnvIndices = None) -> None:
        raise ValueError("set_attr: the replay env's envs share one program; it has no per-env attribute")

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs) -> list:
        raise ValueError(f"env_method({method_name!r}): the replay env's envs are not env objects")

    def env_is_wrapped(self, wrapper_class, indices: VecEnvIndices = None) -> Sequence[bool]:
        return [False for _ in self._get_indices(indices)]
