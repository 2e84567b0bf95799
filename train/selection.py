"""Model selection on the ``validation`` suite only.

The episodes (the one door to the ``validation`` suite, the seeds, what counts as a success) are
``train.episodes``'s.

``evaluate_on_validation`` plays them one after another in this process; ``ValidationPool`` plays
them on worker processes that live as long as the training run (each with its env, so the grasp
banks stay warm), the model handed over as its saved zip at every evaluation.  An episode's status
depends only on the model, the scenario and the seed, so both give the same statuses episode by
episode (tested); while the pool plays, the training env's workers wait, so the cores are free.
"""

from __future__ import annotations

import io
import multiprocessing as mp
import warnings
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from functools import partial
from typing import Callable

import numpy as np

from handover_gym.env import ShadowHandoverEnv
from handover_gym.vector import START_METHOD
from train.agents import save_exclusions
from train.episodes import SELECTION_SEED, SELECTION_SUITE, play, summarize, validation_scenarios

EPISODES_PER_TASK = 4  # a pool task: a few episodes, so that long and short episodes balance out


def validation_statuses(reset: Callable[[], None], act: Callable[[np.ndarray], int], episodes: int,
                        env_kwargs: dict | None = None, suite: str = SELECTION_SUITE) -> list[str]:
    """The status of each of the first ``episodes`` validation episodes, played in this process by a
    policy given as its ``reset`` and ``act``."""
    scenarios = validation_scenarios(suite, episodes)
    env = ShadowHandoverEnv(**(env_kwargs or {}))
    statuses = [play(env, reset, act, s, SELECTION_SEED + i) for i, s in enumerate(scenarios)]
    env.close()
    return statuses


def evaluate_on_validation(reset: Callable[[], None], act: Callable[[np.ndarray], int], episodes: int,
                           env_kwargs: dict | None = None, suite: str = SELECTION_SUITE) -> dict:
    """``summarize`` of a policy's ``validation_statuses``."""
    return summarize(validation_statuses(reset, act, episodes, env_kwargs, suite))


_POOL_WORKER: dict = {}  # in a pool worker: its env, and the policy of the model it last loaded


def _init_pool_worker(algo: str, env_kwargs: dict) -> None:
    import torch

    torch.set_num_threads(1)  # one policy per worker, one core each (train.agents.make_agent)
    _POOL_WORKER.update(algo=algo, env=ShadowHandoverEnv(**env_kwargs), version=None, policy=None)


def _play_task(task: tuple) -> list[str]:
    """The statuses of a task ``(model version, model zip bytes, [(episode index, scenario)])``."""
    from train.agents import AgentPolicy, algo_class

    version, model_zip, items = task
    worker = _POOL_WORKER
    if worker["version"] != version:
        model = algo_class(worker["algo"]).load(io.BytesIO(model_zip), device="cpu")
        worker.update(version=version, policy=AgentPolicy(model, worker["algo"]))
    policy = worker["policy"]
    return [play(worker["env"], policy.reset, policy.act, scenario, SELECTION_SEED + i) for i, scenario in items]


class ValidationPool:
    """The validation evaluations of one training run on ``workers`` spawned processes (module
    docstring); use as a context manager, or ``close`` it.

    A worker that dies (killed, out of memory) breaks the pool (``concurrent.futures`` reports it
    as ``BrokenProcessPool``, where ``multiprocessing.Pool`` would wait for its lost task for
    ever): the pool is started anew and the evaluation played again from its first episode (its
    statuses depend only on the model, the scenarios and the seeds), at most ``RESTARTS`` times per
    evaluation; then ``ChildProcessError`` (an OSError: the CLI's one-line exit 2) says so."""

    RESTARTS = 1

    def __init__(self, algo: str, episodes: int, env_kwargs: dict | None, workers: int):
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ValueError(f"workers must be a positive integer, got {workers!r}")
        scenarios = validation_scenarios(SELECTION_SUITE, episodes)
        self._items = list(enumerate(scenarios))
        self._version = 0
        self._start = partial(ProcessPoolExecutor, workers, mp_context=mp.get_context(START_METHOD),
                              initializer=_init_pool_worker, initargs=(algo, dict(env_kwargs or {})))
        self._pool = self._start()

    def statuses(self, model) -> list[str]:
        """The status of each validation episode (in episode order) under ``model``'s deterministic policy."""
        buffer = io.BytesIO()
        model.save(buffer, exclude=save_exclusions(model))
        self._version += 1
        tasks = [(self._version, buffer.getvalue(), self._items[k:k + EPISODES_PER_TASK])
                 for k in range(0, len(self._items), EPISODES_PER_TASK)]
        for attempt in range(self.RESTARTS + 1):
            try:
                # map hands the tasks to whichever worker is free and returns their results in task order
                return [status for played in self._pool.map(_play_task, tasks) for status in played]
            except BrokenProcessPool:
                self._pool.shutdown(wait=True, cancel_futures=True)
                if attempt == self.RESTARTS:
                    break
                warnings.warn("a validation worker process died; the pool is restarted and the evaluation played again")
                self._pool = self._start()
        raise ChildProcessError(f"validation pool: a worker process died in {self.RESTARTS + 1} attempts at "
                                f"evaluation {self._version}; the run stops (rerun it to resume from its last checkpoint)")

    def evaluate(self, model) -> dict:
        """``summarize`` of ``statuses``."""
        return summarize(self.statuses(model))

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> "ValidationPool":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
