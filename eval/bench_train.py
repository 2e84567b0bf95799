"""``handover bench`` (training section): PPO's training rate against its own vector env's rate.

All figures come from one run of ``run_train_bench``.  The env is ``train/configs/ppo.yml``'s (8
envs in 2 blocks of the batched vector env, this process and one worker, its wrapper and frame
stack, as ``train.train`` builds it), on one object (a cube, so that every process's grasp bank is
warm after its first resets).  Two
copies of it are built: one stepped alone, one PPO learns on; in each of ``ROUNDS`` interleaved
rounds (``eval.rounds``) the first steps ``ROUND_STEPS`` env steps and PPO learns ``ROUND_STEPS``
more (one rollout of n_steps x n_envs and its update), and each rate is its fastest round:

- ``vector_env_steps_per_s``: the vector env without a learner, releasing with p =
  ``release_prior`` per env step, as the untrained policy does (a release ends the episode inside
  the step: the wrapper plays the outcome there, so the work per step depends on how often the
  policy releases);
- ``ppo_train_steps_per_s``: PPO with the config's hyperparameters and release prior (no
  validation evaluations, no checkpoints, no log files), and ``train_over_vector``, its ratio to
  the rate above (goal >= 0.6);
- ``rollout_fraction``: the share of that round's wall time spent collecting the rollout (env steps
  and the policy's forward pass); the rest, ``learner_fraction``, is PPO's gradient updates.

Every round's rates are in ``train_rounds``.
"""

from __future__ import annotations

import time

import numpy as np

from eval.rounds import fastest, interleaved_rounds

OBJECT = {"shape": "cube"}
ROUND_STEPS = 2048  # one PPO rollout (n_steps x n_envs) and its update per round
ROUNDS = 4
WARMUP_STEPS = 100  # vector steps that close every worker's grasps before a timed loop


def _make_env(hyperparams: dict, seed: int):
    from train.train import make_vec_env_for

    config = dict(hyperparams, env_kwargs={**(hyperparams.get("env_kwargs") or {}), "object": OBJECT})
    env = make_vec_env_for(config, seed)
    env.reset()
    for _ in range(WARMUP_STEPS):
        env.step(np.zeros(env.num_envs, dtype=np.int64))
    return env


def run_train_bench(seed: int = 0) -> dict:
    """The figures of the module docstring."""
    import torch
    from stable_baselines3.common.logger import Logger

    from train.train import build_model, load_config, rollout_timer

    torch.set_num_threads(1)  # as train.train
    hyperparams, settings = load_config("ppo")
    if hyperparams["n_steps"] * hyperparams["n_envs"] != ROUND_STEPS:
        raise ValueError(f"ppo.yml: n_steps x n_envs must be ROUND_STEPS={ROUND_STEPS} for one update per round")
    alone, learning = _make_env(hyperparams, seed), _make_env(hyperparams, seed)
    model = build_model("ppo", hyperparams, settings, learning, seed)
    model.set_logger(Logger(folder=None, output_formats=[]))  # nothing written to disk
    rng = np.random.default_rng(seed)
    rollout_fraction: list[float] = []

    def step_alone() -> float:
        start = time.perf_counter()
        for _ in range(ROUND_STEPS // alone.num_envs):
            alone.step((rng.random(alone.num_envs) < settings["release_prior"]).astype(np.int64))
        return ROUND_STEPS / (time.perf_counter() - start)

    def learn() -> float:
        clock, steps_before = rollout_timer(), model.num_timesteps
        start = time.perf_counter()
        model.learn(ROUND_STEPS, callback=clock, reset_num_timesteps=False)
        wall_s = time.perf_counter() - start
        rollout_fraction.append(clock.rollout_s / wall_s)
        return (model.num_timesteps - steps_before) / wall_s

    try:
        rounds = interleaved_rounds({"vector": step_alone, "ppo": learn}, ROUNDS)
    finally:
        alone.close()
        learning.close()
    rate = fastest(rounds)
    fastest_learn = int(np.argmax(rounds["ppo"]))
    return {"vector_env_steps_per_s": rate["vector"], "ppo_train_steps_per_s": rate["ppo"],
            "train_over_vector": rate["ppo"] / rate["vector"],
            "rollout_fraction": rollout_fraction[fastest_learn],
            "learner_fraction": 1.0 - rollout_fraction[fastest_learn],
            "train_rounds": {"vector_env_steps_per_s": rounds["vector"], "ppo_train_steps_per_s": rounds["ppo"],
                             "rollout_fraction": rollout_fraction}}
