"""Observation normalisation shipped inside the agent: a fixed standardising feature extractor.

The ``features`` observation mixes scales (the pull's key feature Δf_L has a standard deviation
far below the others': docs/policies.md, "The RL set-up"), and an MLP's first layer starts with weights of one
scale.  The supervised classifier standardises its inputs by its data's mean and std
(``train.classifier.fit``); the RL agents do the same, with statistics computed **once**, before
training, from ``STAT_EPISODES`` never-release rollouts of the training distribution
(``train.classifier.collect``: the env's own sampler, never a suite) and then frozen.

They live in the policy as ``Standardize``'s keyword arguments (``policy_kwargs``), which SB3 saves
in the model's zip: loading an agent by name (``train.agent_policy.make_agent``) rebuilds the same
extractor with the same statistics, so the harness plays the agent normalised exactly as it was
trained, with no second file.  Unlike ``VecNormalize`` (running statistics, a separate pickle to
ship and to freeze), nothing here changes after the run starts, so a checkpoint and a resumed run
see the same inputs.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor


STAT_EPISODES = 20  # ~8k samples of ~400 steps each; every feature's std is then known to a few %
STD_FLOOR = 1e-6  # a feature constant in the rollouts (e.g. an unused channel) passes through unscaled


def observation_statistics(frames: int, episodes: int = STAT_EPISODES) -> tuple[list[float], list[float]]:
    """(mean, std) of one observation over ``episodes`` never-release rollouts, tiled ``frames``
    times as ``VecFrameStack`` concatenates frames (oldest first), as plain lists for policy_kwargs."""
    from train.classifier import collect

    inputs, _ = collect(episodes, frames=1)
    mean, std = inputs.mean(0), np.maximum(inputs.std(0), STD_FLOOR)
    return np.tile(mean, frames).astype(float).tolist(), np.tile(std, frames).astype(float).tolist()


def recorded_statistics(episodes: list, frames: int, observation: str = "features", window: int = 5
                        ) -> tuple[list[float], list[float]]:
    """``observation_statistics`` of recorded never-release rollouts (``replay.RecordedEpisode``s:
    the observations the env gave, bit for bit), for training on recordings."""
    inputs = np.concatenate([e.observations(observation, window) for e in episodes])
    mean, std = inputs.mean(0).ravel(), np.maximum(inputs.std(0), STD_FLOOR).ravel()  # a window mode: flattened
    return np.tile(mean, frames).astype(float).tolist(), np.tile(std, frames).astype(float).tolist()


class Standardize(BaseFeaturesExtractor):
    """``(x - mean) / std`` with frozen statistics (buffers, not parameters: no gradient moves them)."""

    def __init__(self, observation_space: gym.spaces.Box, mean: list[float], std: list[float]):
        width = int(np.prod(observation_space.shape))
        if len(mean) != width or len(std) != width:
            raise ValueError(f"Standardize: mean and std need {width} entries (the observation's), "
                             f"got {len(mean)} and {len(std)}")
        super().__init__(observation_space, features_dim=width)
        self.register_buffer("mean", torch.as_tensor(mean, dtype=torch.float32))
        self.register_buffer("std", torch.as_tensor(std, dtype=torch.float32))

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        return (observations.flatten(1) - self.mean) / self.std
