"""``handover bench`` (training section): PPO's training rate against its own vector env's rate.

All figures come from one run of ``run_train_bench``.  The env is ``train/configs/ppo.yml``'s (8
envs on 2 workers of the batched vector env, its wrapper and frame stack, as ``train.train`` builds
it), on one object (a cube, so that every worker's grasp bank is warm after its first resets):

- ``vector_env_steps_per_s``: the vector env stepped ``TRAIN_STEPS`` times without a learner,
  releasing with p = ``release_prior`` per env step, as the untrained policy does (a release ends
  the episode inside the step: the wrapper plays the outcome there, so the work per step depends
  on how often the policy releases);
- ``ppo_train_steps_per_s``: PPO with the config's hyperparameters and release prior learning
  ``TRAIN_STEPS`` env steps on a fresh copy of that env (no validation evaluations, no
  checkpoints), and ``train_over_vector``, its ratio to the rate above (goal >= 0.6);
- ``rollout_fraction``: the share of that training wall time spent collecting rollouts (env steps
  and the policy's forward pass); the rest, ``learner_fraction``, is PPO's gradient updates.
"""

from __future__ import annotations

import time

import numpy as np

OBJECT = {"shape": "cube"}
TRAIN_STEPS = 8192  # 4 PPO updates of n_steps x n_envs = 2048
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

    from train.train import build_model, load_config, rollout_timer

    torch.set_num_threads(1)  # as train.train: one core for the env workers' physics, one for the learner
    hyperparams, settings = load_config("ppo")
    env = _make_env(hyperparams, seed)
    rng = np.random.default_rng(seed)
    start = time.perf_counter()
    for _ in range(TRAIN_STEPS // env.num_envs):
        env.step((rng.random(env.num_envs) < settings["release_prior"]).astype(np.int64))
    vector_rate = TRAIN_STEPS / (time.perf_counter() - start)
    env.close()

    env = _make_env(hyperparams, seed)
    model = build_model("ppo", hyperparams, settings, env, seed)
    clock = rollout_timer()
    start = time.perf_counter()
    model.learn(TRAIN_STEPS, callback=clock)
    wall_s = time.perf_counter() - start
    env.close()
    train_rate = model.num_timesteps / wall_s
    return {"vector_env_steps_per_s": vector_rate, "ppo_train_steps_per_s": train_rate,
            "train_over_vector": train_rate / vector_rate, "rollout_fraction": clock.rollout_s / wall_s,
            "learner_fraction": 1.0 - clock.rollout_s / wall_s}
