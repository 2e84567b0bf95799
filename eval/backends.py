"""Where the harness's episodes run: this process, local worker processes, or a Ray cluster.

Every backend takes the same task list — (policy name, suite index, scenario, seed) — and hands
each finished episode's record to ``record`` as soon as it arrives, in the order episodes finish;
the harness writes it to ``episodes.jsonl`` at once, so a run killed on any backend resumes from
what was recorded.  A record depends only on its task (the seed fixes the episode), so all
backends give the same records, wall times aside.

=========  ===========================================================================================
backend    runs the episodes in
=========  ===========================================================================================
local      one process (``workers=1``) or ``workers`` "spawn" processes, each building one env and
           its policies once (``handover_gym.worker_pool``); a worker that dies, or hangs past its
           deadline, is killed and replaced, and its episode played again
ray        ``workers`` Ray actors (default: one per CPU of the cluster), each building one env and its
           policies once; ``address`` joins a running cluster (``ray start --head`` on one machine,
           ``ray start --address HEAD:6379`` on the others), None starts a local Ray instance for
           the run.  Every node needs this package installed (``pip install -e ".[distributed]"``).
=========  ===========================================================================================
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from handover_gym.worker_pool import WorkerPool

BACKENDS = ("local", "ray")


def run_local(tasks: Sequence[tuple], record: Callable[[dict], None], runner_factory: Callable, args: tuple,
              workers: int, **pool_options) -> None:
    """``runner_factory(*args)`` builds a callable that plays one task; in this process when
    ``workers`` is 1, else once in each of ``workers`` processes of a ``handover_gym.worker_pool``
    pool (``pool_options``: its deadline's ``floor_s``, ``factor``, ``startup_s``): a worker that
    dies, or gives no answer within the pool's deadline (by default ``DEADLINE_FACTOR`` times the
    slowest episode seen, at least ``DEADLINE_FLOOR_S``), is replaced and its episode played again, so every task is recorded exactly once; a task lost ``MAX_TASK_ATTEMPTS`` times
    ends the run with WorkerProcessLost (the tasks recorded stay recorded; a resume plays the
    others).  An exception raised by a task is raised here, with the worker's traceback as a note.
    """
    if workers == 1 or len(tasks) <= 1:
        if tasks:
            runner = runner_factory(*args)
            for task in tasks:
                record(runner(task))
        return
    with WorkerPool(runner_factory, args, workers, what="handover eval", **pool_options) as pool:
        pool.map(tasks, lambda index, episode: record(episode))


def run_ray(tasks: Sequence[tuple], record: Callable[[dict], None], runner_factory: Callable, args: tuple,
            workers: int | None = None, address: str | None = None) -> None:
    """The same on Ray actors (``ray.util.ActorPool``): one runner per actor, tasks handed to the
    next free actor, records passed to ``record`` as they finish."""
    if not tasks:
        return
    from train.cluster import ray_session

    with ray_session(address, num_cpus=workers) as ray:
        from ray.util import ActorPool

        if workers is None:
            workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
        actor_class = ray.remote(num_cpus=1)(_RayRunner)
        actors = [actor_class.remote(runner_factory, args) for _ in range(min(workers, len(tasks)))]
        for episode in ActorPool(actors).map_unordered(lambda actor, task: actor.run.remote(task), tasks):
            record(episode)


class _RayRunner:
    """A Ray actor around one episode runner (built once, in the actor's process)."""

    def __init__(self, runner_factory: Callable, args: tuple):
        self.runner = runner_factory(*args)

    def run(self, task: tuple) -> dict:
        return self.runner(task)
