"""``handover_gym/ReplayHandover-v0``: the release decision over recorded episodes, no physics.

A recorded episode (``replay.RecordedEpisode``, with its labels) holds everything a release policy
can meet in it: the observation at every step of the never-release rollout (the world runs as
under ``never`` until the release), and what a release at each step earns (its exact label, from
played branches).  So the episode of any policy is: the recorded observations up to its release,
then the label's reward; or, held to the end, the never-release outcome.  ``ReplayHandoverEnv``
plays that, and ``ReplayVectorEnv`` plays it for many envs at once as one numpy program
(``train.replay_vec_env`` wraps it as an SB3 ``VecEnv``).

## Action Space

``Discrete(2)``: 0 keep holding, 1 release (final), as ``ShadowHandoverEnv``.

## Observation Space

That of ``ShadowHandoverEnv(observation=..., window=...)``; the values are the real env's, bit
for bit (``RecordedEpisode.observations``).

## Rewards

Zero until the end.  A release at step ``k`` ends the episode with ``labels.reward[k]``, the
reward the real env gives at the end of that release's branch; holding to the end ends it with
the never-release outcome's reward.  An episode's return therefore equals the real env's for
the same actions on the same episode (the real env runs on after the release for the branch's
steps, whose actions it ignores; here the episode ends at the release).

## Starting State

``reset`` draws a recorded episode uniformly with the env's generator (or takes
``options["episode"]``, its position in the dataset).

## Episode End

``terminated`` at a release or at the recorded end; ``truncated`` when the release's branch (or
the recorded rollout) became physically unstable.  ``info`` holds the recorded ground truth of the
step (``time_s``, ``active_events``, ``pull_in_progress``, ``receiver_can_carry``, ``released``) and
``episode``; the last step adds ``outcome``: ``status``, ``latency_s``, ``release_step``.  A
release's last observation is the one it answered (the branch's later ones are not recorded).

## Arguments

``dataset``: a ``replay.Dataset`` or the path of a recorded file (``handover record``), whose
episodes carry labels; ``observation``, ``window``: as ``ShadowHandoverEnv``'s.

## Version History

* v0: first release.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from handover_gym.observations import DEFAULT_WINDOW, observation_shape
from handover_gym.replay import recording_file
from handover_gym.replay.episodes import TRUNCATED, Dataset, RecordedEpisode

RESET_OPTION_KEYS = ("episode",)


def _dataset(dataset: Dataset | str | Path) -> Dataset:
    data = recording_file.load(dataset) if isinstance(dataset, (str, Path)) else dataset
    if not isinstance(data, Dataset) or not data.episodes:
        raise ValueError("dataset must be a replay.Dataset (or its file) holding at least one episode")
    unlabelled = [e.index for e in data.episodes if e.labels is None]
    if unlabelled:
        raise ValueError(f"dataset: episodes {unlabelled[:5]} have no labels (record them with labels)")
    return data


def _action(action) -> bool:
    value = np.asarray(action)
    if value.shape != () or not (np.issubdtype(value.dtype, np.integer) or value.dtype == np.bool_) \
            or int(value) not in (0, 1):
        raise ValueError(f"action must be 0 (hold) or 1 (release), got {action!r}")
    return bool(value)


class ReplayHandoverEnv(gym.Env):
    """The release decision over a recorded dataset (module docstring)."""

    metadata = {"render_modes": []}

    def __init__(self, dataset: Dataset | str | Path, observation: str = "features", window: int = DEFAULT_WINDOW):
        self.dataset = _dataset(dataset)
        self.observation_mode, self.window = observation, window
        self.observation_space = spaces.Box(-np.inf, np.inf, observation_shape(observation, window), np.float32)
        self.action_space = spaces.Discrete(2)
        self._episode: RecordedEpisode | None = None
        self._observations: np.ndarray | None = None
        self._k = 0
        self._finished = False

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        options = {} if options is None else options
        unknown = sorted(set(options) - set(RESET_OPTION_KEYS))
        if unknown:
            raise ValueError(f"options: unknown key(s) {unknown}; allowed keys are {list(RESET_OPTION_KEYS)}")
        super().reset(seed=seed)
        n = len(self.dataset.episodes)
        index = options.get("episode")
        if index is None:
            index = int(self.np_random.integers(n))
        elif isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 0 <= index < n:
            raise ValueError(f"options['episode'] must be an integer in [0, {n}), got {index!r}")
        self._episode_index = int(index)
        self._episode = self.dataset.episodes[self._episode_index]
        self._observations = self._episode.observations(self.observation_mode, self.window)
        self._k, self._finished = 0, False
        return self._observations[0], self._info()

    def step(self, action):
        if self._episode is None or self._finished:
            raise ResetNeeded("call reset() before step() (and after an episode's end)")
        episode, k = self._episode, self._k
        if _action(action):
            self._finished = True
            status = str(episode.labels.status[k])
            info = self._info()
            info["outcome"] = {"status": status, "latency_s": _none_if_nan(episode.labels.latency_s[k]),
                               "release_step": k}
            truncated = status == TRUNCATED
            return self._observations[k], float(episode.labels.reward[k]), not truncated, truncated, info
        self._k = k = k + 1
        if k < episode.steps:
            return self._observations[k], 0.0, False, False, self._info()
        self._finished = True
        info = self._info()
        info["outcome"] = {"status": episode.end_status, "latency_s": None, "release_step": None}
        truncated = episode.end_status == TRUNCATED
        return self._observations[k], episode.end_reward, not truncated, truncated, info

    def _info(self) -> dict:
        info = self._episode.info(self._k)
        info["episode"] = self._episode_index
        return info


def _none_if_nan(value: float) -> float | None:
    return None if np.isnan(value) else float(value)


class ReplayVectorEnv:
    """``num_envs`` ``ReplayHandoverEnv``s as one numpy program: the observations of every
    episode in one array, each env an (episode, step) pair, a step one gather.  Finished envs
    draw their next episode in the same step (same-step autoreset, as ``vector.BatchedVectorEnv``);
    ``step`` returns (observations, rewards, terminated, truncated, final observations of the
    envs that ended)."""

    render_mode = None  # nothing to render: no physics runs

    def __init__(self, dataset: Dataset | str | Path, num_envs: int, observation: str = "features",
                 window: int = DEFAULT_WINDOW, seed: int | None = None):
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        data = _dataset(dataset)
        self.num_envs = num_envs
        self.single_observation_space = spaces.Box(-np.inf, np.inf, observation_shape(observation, window),
                                                   np.float32)
        self.single_action_space = spaces.Discrete(2)
        episodes = data.episodes
        self.steps = np.array([e.steps for e in episodes])
        self._obs_start = np.concatenate([[0], np.cumsum(self.steps + 1)[:-1]])
        # every episode's observations in one array, each built, copied in and dropped (not kept in the
        # episode's cache): one copy of them in memory, not two (a window mode's run several GB each)
        self._obs = np.empty((int(np.sum(self.steps + 1)), *self.single_observation_space.shape), np.float32)
        for start, e in zip(self._obs_start, episodes):
            self._obs[start:start + e.steps + 1] = e.observations(observation, window, cache=False)
        self._release_reward = np.concatenate([e.labels.reward for e in episodes])
        self._release_truncated = np.concatenate([e.labels.status == TRUNCATED for e in episodes])
        self._label_start = np.concatenate([[0], np.cumsum(self.steps)[:-1]])
        self._end_reward = np.array([e.end_reward for e in episodes])
        self._end_truncated = np.array([e.end_status == TRUNCATED for e in episodes])
        self._can_carry = np.concatenate([e.receiver_can_carry for e in episodes])  # per observation, as _obs
        self._pull = np.concatenate([e.pull_in_progress for e in episodes])
        self._rng = np.random.default_rng(seed)
        self.episode = np.zeros(num_envs, np.int64)
        self.k = np.zeros(num_envs, np.int64)

    def release_reward(self, episode: np.ndarray, k: np.ndarray) -> np.ndarray:
        """The exact label's reward: what a release at step ``k`` (< the episode's steps) of each
        ``episode`` earns (training's shaping potential, ``train.replay_vec_env``)."""
        return self._release_reward[self._label_start[episode] + k]

    def ground_truth(self, episode: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(receiver_can_carry, pull_in_progress)`` of observation ``k`` of each ``episode``: the
        recorded ``info`` (privileged: for training's critic and the ablation's potential only)."""
        rows = self._obs_start[episode] + k
        return self._can_carry[rows], self._pull[rows]

    def reset(self, seed: int | None = None) -> np.ndarray:
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        self.episode = self._rng.integers(len(self.steps), size=self.num_envs)
        self.k[:] = 0
        return self._obs[self._obs_start[self.episode]]

    def step(self, actions) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs,) or not (np.issubdtype(actions.dtype, np.integer)
                                                      or actions.dtype == np.bool_) or np.any((actions != 0) & (actions != 1)):
            raise ValueError(f"actions must be {self.num_envs} integers, each 0 (hold) or 1 (release)")
        release = actions.astype(bool)
        episode, k = self.episode, self.k
        label = self._label_start[episode] + k
        k_next = k + 1
        at_end = ~release & (k_next == self.steps[episode])
        rewards = np.where(release, self._release_reward[label], 0.0)
        rewards[at_end] = self._end_reward[episode[at_end]]
        truncated = (release & self._release_truncated[label]) | (at_end & self._end_truncated[episode])
        done = release | at_end
        terminated = done & ~truncated
        final_obs = self._obs[self._obs_start[episode[done]] + np.where(release[done], k[done], k_next[done])]
        n_done = int(done.sum())
        if n_done:
            episode[done] = self._rng.integers(len(self.steps), size=n_done)
            k_next[done] = 0
        self.k = k_next
        return self._obs[self._obs_start[episode] + k_next], rewards, terminated, truncated, final_obs
