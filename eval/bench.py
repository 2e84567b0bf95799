"""``handover bench``: the cost of the inner loop against the raw physics, measured in one run.

The paper's rotate-then-pull scenario runs through ``GraspSession.step`` (person, BioTac force
source, effort controller with three Jacobians, physics, instability check, bookkeeping).  In that same
run ``World.step`` clocks the time spent inside ``mj_step`` itself, so both figures come from the
same substeps on the same states:

- ``physics_steps_per_s``: substeps per second of ``mj_step`` alone;
- ``world_steps_per_s``: substeps per second of the whole loop;
- ``world_over_physics``: their ratio (goal >= 0.85: Python at most 15 % of the physics);
- ``python_us_per_sample``: the loop's time outside ``mj_step`` per sensor sample;
- ``sensor_us_per_sample``: of that, the BioTac model and the paper's estimator (the force
  source's ``measure``: contacts to readings, tare, Eq. 1-2, frames), and ``sensor_over_physics``,
  its share of the physics of one sample (goal <= 0.10).

``world_over_physics_oracle`` is the same ratio with the ground-truth force source instead of the
BioTac (the inner loop without the sensor model).

The figures come from the fastest of ``ROUNDS`` rounds (the usual estimator of a cost when other
work on the machine can only slow it down), all from that one round: a ratio of minima taken from
different rounds would divide times that were never measured together.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from eval.bench_scale import hold_steps, run_scale_bench
from eval.bench_train import run_train_bench
from handover_gym.observations import DEVIATION_E, FEATURES_DIM, LOAD_CHANGE
from handover_gym.scenarios import PerturbationEvent
from handover_gym.session import GraspSession

BENCH_EVENTS = (
    PerturbationEvent("rotate_cw", start=0.2, duration=0.6, magnitude=0.05),
    PerturbationEvent("pull", start=1.0, duration=1.0, magnitude=4.0),
)
SAMPLES_PER_ROUND = 200  # 2 s of episode per round
ROUNDS = 5


class _TimedForceSource:
    """Wraps a force source and clocks its ``measure`` calls."""

    def __init__(self, source):
        self.source, self.name, self.time_s = source, source.name, 0.0

    def reset(self, world, rng) -> None:
        self.source.reset(world, rng)

    def measure(self, world):
        start = time.perf_counter()
        estimate = self.source.measure(world)
        self.time_s += time.perf_counter() - start
        return estimate


def _time_round(session: GraspSession, state: np.ndarray) -> tuple[float, float, float]:
    """(loop seconds, mj_step seconds, sensor seconds) of one round from ``state``."""
    world = session.world
    world.set_state(state)
    session.person.reset()
    session.t0 = world.data.time
    world.physics_time_s = 0.0
    session.force_source.time_s = 0.0
    start = time.perf_counter()
    for _ in range(SAMPLES_PER_ROUND):
        session.step()
    return time.perf_counter() - start, world.physics_time_s, session.force_source.time_s


def _run_rounds(force_source: str, seed: int) -> tuple[GraspSession, float, float, float]:
    """(session, loop s, mj_step s, sensor s) of the fastest (smallest loop time) of ``ROUNDS`` rounds."""
    session = GraspSession(force_source=force_source)
    session.force_source = _TimedForceSource(session.force_source)
    session.reset(np.random.default_rng(seed), BENCH_EVENTS)
    state = session.world.get_state()
    fastest = min((_time_round(session, state) for _ in range(ROUNDS)), key=lambda r: r[0])
    return (session, *fastest)


def run_bench(seed: int = 0) -> dict:
    session, loop_s, physics_s, sensor_s = _run_rounds("biotac", seed)
    _, oracle_loop_s, oracle_physics_s, _ = _run_rounds("oracle", seed)
    substeps = SAMPLES_PER_ROUND * session.nstep
    return {
        "sensor_us_per_sample": 1e6 * sensor_s / SAMPLES_PER_ROUND,
        "sensor_over_physics": sensor_s / physics_s,
        "physics_steps_per_s": substeps / physics_s,
        "world_steps_per_s": substeps / loop_s,
        "world_over_physics": physics_s / loop_s,
        "world_over_physics_oracle": oracle_physics_s / oracle_loop_s,
        "python_us_per_sample": 1e6 * (loop_s - physics_s) / SAMPLES_PER_ROUND,
        "substeps_per_sample": session.nstep,
        "timestep_s": session.world.model.opt.timestep,
    }


def run_gmm_bench(repeats: int = 5000) -> dict:
    """``gmm_decision_us``: one GMM–Bayes decision on an event sample (features, two mixtures,
    Bayes update), from the shipped model's parameters; ``sklearn_score_us``: scikit-learn's
    ``score_samples`` on one sample of the same mixtures, for scale."""
    import timeit

    from sklearn.mixture import GaussianMixture

    from baselines.gmm_bayes import GmmBayesPolicy, load_model

    model = load_model()
    policy = GmmBayesPolicy(model)
    observation = np.zeros(FEATURES_DIM, dtype=np.float32)
    observation[LOAD_CHANGE] = 1.0  # an event: Δᴮf_L far above Δf_th
    observation[DEVIATION_E] = np.random.default_rng(0).normal(size=9)
    decision_s = min(timeit.repeat(lambda: policy.act(observation), number=repeats, repeat=3)) / repeats
    gm = GaussianMixture(n_components=model.pull.n_components, covariance_type="full")
    gm.weights_, gm.means_ = model.pull.weights, model.pull.means
    gm.precisions_cholesky_ = model.pull.precisions_cholesky
    gm.covariances_ = np.linalg.inv(np.einsum("kij,klj->kil", gm.precisions_cholesky_, gm.precisions_cholesky_))
    x = np.zeros((1, 6))
    sklearn_s = min(timeit.repeat(lambda: gm.score_samples(x), number=500, repeat=3)) / 500
    return {"gmm_decision_us": 1e6 * decision_s, "sklearn_score_us": 1e6 * sklearn_s}


def write_bench(out_dir: Path) -> dict:
    out_dir.mkdir(parents=True, exist_ok=True)
    figures = run_bench() | run_env_bench() | run_gmm_bench() | run_scale_bench() | run_train_bench()
    (out_dir / "bench.json").write_text(json.dumps(figures, indent=2) + "\n")
    return figures


# ---- the Gymnasium environment ----------------------------------------------------------------

ENV_STEPS = 1000  # per round


def run_env_bench(seed: int = 0) -> dict:
    """The environment's figures:

    - ``env_steps_per_s``: one process, default kwargs (sampled scenarios, resets included), the
      grasp bank prefilled for every object the sampler draws; ``ROUNDS`` rounds of
      ``ENV_STEPS`` hold-only steps, the fastest round;
    - ``env_over_physics``: ``mj_step`` time inside that round's steps over its wall time (both from
      the same round, as ``run_bench``'s ratio);
    - ``reset_ms``: a reset with the grasp bank warm; ``reset_cold_ms``: the first reset of an
      object, when the bank closes its grasps; ``episode_ms``: the steps of one 4 s episode at the
      fastest round's rate.

    The vector envs' figures are ``bench_scale``'s.
    """
    from handover_gym.env import ShadowHandoverEnv
    from handover_gym.scenarios import paper_protocol

    env = ShadowHandoverEnv()
    scenario = paper_protocol()[0]
    start = time.perf_counter()
    env.reset(seed=seed, options={"scenario": scenario})
    reset_cold_s = time.perf_counter() - start
    start = time.perf_counter()
    for k in range(20):
        env.reset(seed=seed + k, options={"scenario": scenario})
    reset_s = (time.perf_counter() - start) / 20
    env.prefill_grasp_bank()
    env.reset(seed=seed)

    # the prefill built a world for every object the sampler draws, and the env keeps them all
    # (OBJECTS_KEPT), so the env's physics clock loses no world within a round
    def round_s() -> tuple[float, float]:
        physics_before, start = env.physics_time_s, time.perf_counter()
        hold_steps([env], ENV_STEPS)
        return time.perf_counter() - start, env.physics_time_s - physics_before

    elapsed, physics = min((round_s() for _ in range(ROUNDS)), key=lambda r: r[0])
    env.close()
    return {
        "env_steps_per_s": ENV_STEPS / elapsed,
        "env_over_physics": physics / elapsed,
        "reset_ms": 1e3 * reset_s,
        "reset_cold_ms": 1e3 * reset_cold_s,
        "episode_ms": 1e3 * elapsed / ENV_STEPS * 400,
    }
