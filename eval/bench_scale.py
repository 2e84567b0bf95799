"""``handover bench`` (scale section): vector envs and harness backends against one env in this process.

All figures come from one run of ``run_scale_bench``, every rate from hold-only steps on the same
object (a cube, so every process's grasp bank is warm after its first reset):

- ``inprocess_steps_per_s``: one env stepped in this process;
- ``async2_over_inprocess``: Gymnasium's ``AsyncVectorEnv`` (one env per process, a pipe round
  trip per env per step) with 2 workers, over the in-process rate — the figure before batching;
  ``vec1_over_inprocess``: the same with 1 worker (the round trip's cost), and ``vec2_speedup``:
  2 of its workers over 1;
- ``batched2_over_inprocess``: ``handover_gym.vector.BatchedVectorEnv`` with 2 workers of
  ``ENVS_PER_WORKER`` envs each (one message per worker per step), over the in-process rate
  (goal >= 1.8 on 2 cores);
- ``batched_per_worker_over_inprocess``: one batched worker of ``ENVS_PER_WORKER`` envs, over the
  in-process rate (goal >= 0.9: the round trip paid once per block);
- ``harness_local_episodes_per_s``, ``harness_ray_episodes_per_s`` and ``ray_over_local``: the
  harness on the first ``HARNESS_EPISODES`` of ``validation`` with ``never``, 2 workers, start-up
  included (pool spawn, Ray's local instance) as a user meets it (goal >= 0.8).
"""

from __future__ import annotations

import tempfile
import time

import numpy as np

from handover_gym.env import ShadowHandoverEnv
from handover_gym.vector import BatchedVectorEnv, make_env_fn

ENV_ID = "handover_gym/ShadowHandover-v1"
OBJECT = {"shape": "cube"}
STEPS = 1000  # per env, after a warm-up of WARMUP_STEPS
WARMUP_STEPS = 50
ENVS_PER_WORKER = 4
HARNESS_EPISODES = 100


def _inprocess_rate(seed: int = 0) -> float:
    env = ShadowHandoverEnv(object=OBJECT)
    env.reset(seed=seed)
    for _ in range(WARMUP_STEPS):
        env.step(0)
    start = time.perf_counter()
    for _ in range(STEPS):
        _, _, terminated, truncated, _ = env.step(0)
        if terminated or truncated:
            env.reset()
    rate = STEPS / (time.perf_counter() - start)
    env.close()
    return rate


def vector_steps_per_s(envs, seed: int = 0) -> float:
    """Env steps per second of a Gymnasium vector env (``num_envs`` envs per ``step``) over ``STEPS``
    hold-only steps after ``WARMUP_STEPS`` that warm the workers' grasp banks; closes ``envs``."""
    n = envs.num_envs
    envs.reset(seed=seed)
    actions = np.zeros(n, dtype=np.int64)
    for _ in range(WARMUP_STEPS):
        envs.step(actions)
    start = time.perf_counter()
    for _ in range(STEPS):
        envs.step(actions)
    rate = n * STEPS / (time.perf_counter() - start)
    envs.close()
    return rate


def _harness_rate(backend: str) -> float:
    from eval.harness import evaluate
    from handover_gym.suites import load_suite

    suite = load_suite("validation")[:HARNESS_EPISODES]
    with tempfile.TemporaryDirectory() as out_dir:
        start = time.perf_counter()
        evaluate(suite, ["never"], out_dir, workers=2, backend=backend, progress=False)
        return HARNESS_EPISODES / (time.perf_counter() - start)


def run_scale_bench() -> dict:
    """The figures of the module docstring; the Ray ones only where Ray is installed."""
    import gymnasium as gym

    inprocess = _inprocess_rate()
    async1 = vector_steps_per_s(gym.make_vec(ENV_ID, num_envs=1, vectorization_mode="async", object=OBJECT))
    async2 = vector_steps_per_s(gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="async", object=OBJECT))
    fn = make_env_fn(ENV_ID, object=OBJECT)
    batched2 = vector_steps_per_s(BatchedVectorEnv([fn] * (2 * ENVS_PER_WORKER), num_workers=2))
    batched1 = vector_steps_per_s(BatchedVectorEnv([fn] * ENVS_PER_WORKER, num_workers=1))
    figures = {
        "inprocess_steps_per_s": inprocess,
        "async2_over_inprocess": async2 / inprocess,
        "vec1_over_inprocess": async1 / inprocess,
        "vec2_speedup": async2 / async1,
        "batched2_steps_per_s": batched2,
        "batched2_over_inprocess": batched2 / inprocess,
        "batched_per_worker_over_inprocess": batched1 / inprocess,
    }
    local = _harness_rate("local")
    figures["harness_local_episodes_per_s"] = local
    try:
        import ray  # noqa: F401
    except ImportError:
        return figures
    ray_rate = _harness_rate("ray")
    return figures | {"harness_ray_episodes_per_s": ray_rate, "ray_over_local": ray_rate / local}
