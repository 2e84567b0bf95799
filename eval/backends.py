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
           its policies once; a worker that dies is replaced and its episode played again
ray        ``workers`` Ray actors (default: one per CPU of the cluster), each building one env and its
           policies once; ``address`` joins a running cluster (``ray start --head`` on one machine,
           ``ray start --address HEAD:6379`` on the others), None starts a local Ray instance for
           the run.  Every node needs this package installed (``pip install -e ".[distributed]"``).
=========  ===========================================================================================
"""

from __future__ import annotations

import multiprocessing
import socket
import traceback
from collections import Counter, deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait

BACKENDS = ("local", "ray")
START_METHOD = "spawn"  # the env uses numba and MuJoCo: no fork of a process that may run threads
MAX_TASK_ATTEMPTS = 3  # a task whose worker died this many times is not tried again (it kills its worker)
WORKER_EXIT_S = 10.0  # how long a worker told to end may take before it is killed
RAY_CONNECT_S = 5.0  # how long the cluster's address may take to accept a connection (Ray itself retries for minutes)
RAY_NAMED_ADDRESSES = ("auto", "local")  # ray.init's addresses that are no HOST:PORT

def _worker_main(connection, runner_factory: Callable, args: tuple) -> None:
    """A local worker process: builds its runner once, then plays each task it receives on its own
    pipe and sends back ``(True, record)`` or ``(False, exception)``; ends on None, or when this
    process's parent is gone (the pipe's end of file)."""
    try:
        runner, error = runner_factory(*args), None
    except Exception as err:  # said by each task, so that the run names it
        runner, error = None, err
    while True:
        try:
            task = connection.recv()
        except EOFError:
            return
        if task is None:
            return
        try:
            if error is not None:
                raise error
            reply = (True, runner(task))
        except Exception as err:
            err.add_note("(in a worker process:)\n" + traceback.format_exc())
            reply = (False, err)
        connection.send(reply)


class WorkerProcessLost(ChildProcessError):
    """A local worker process died (killed, out of memory, crashed) playing the same task
    ``MAX_TASK_ATTEMPTS`` times.  A ChildProcessError, so an OSError: the CLI says it in one line."""


@dataclass
class _Worker:
    process: multiprocessing.process.BaseProcess
    connection: Connection  # this process's end of the worker's own pipe
    task: tuple | None = None  # (place in the task list, task) being played, None when idle


def run_local(tasks: Sequence[tuple], record: Callable[[dict], None], runner_factory: Callable, args: tuple,
              workers: int) -> None:
    """``runner_factory(*args)`` builds a callable that plays one task; in this process when
    ``workers`` is 1, else once in each of ``workers`` spawned processes.

    Each worker has a pipe of its own (no lock shared between workers, so a worker killed at any
    moment cannot block the others, as it can in ``multiprocessing.Pool`` or
    ``concurrent.futures.ProcessPoolExecutor``), and at most one task at a time.  A worker that
    dies (SIGKILL, out of memory, a crash), busy or idle, is replaced by a new one, and the task
    it was playing, not recorded, is played again: every task is recorded exactly once.  A task
    whose worker dies ``MAX_TASK_ATTEMPTS`` times ends the run with WorkerProcessLost (the tasks
    recorded stay recorded; a resume plays the others).  An exception raised by a task is raised
    here, with the worker's traceback as a note.
    """
    if workers == 1 or len(tasks) <= 1:
        if tasks:
            runner = runner_factory(*args)
            for task in tasks:
                record(runner(task))
        return
    context = multiprocessing.get_context(START_METHOD)
    queue, attempts, pool = deque(enumerate(tasks)), Counter(), []

    def start() -> _Worker:
        mine, theirs = context.Pipe()
        process = context.Process(target=_worker_main, args=(theirs, runner_factory, args), daemon=True)
        process.start()
        theirs.close()  # the worker's end lives in the worker only: its death is this end's EOF
        return _Worker(process, mine)

    def lose(worker: _Worker) -> None:
        """``worker`` is dead: its task goes back to the front of the queue."""
        pool.remove(worker)
        worker.connection.close()
        if worker.task is not None:
            index, task = worker.task
            attempts[index] += 1
            if attempts[index] >= MAX_TASK_ATTEMPTS:
                raise WorkerProcessLost(
                    f"a worker process died {attempts[index]} times playing task {index} of {len(tasks)} "
                    f"(killed, out of memory or crashed); {len(queue) + 1 + sum(w.task is not None for w in pool)} "
                    "tasks are not recorded: run again to play them")
            queue.appendleft(worker.task)

    try:
        while queue or any(w.task is not None for w in pool):
            while len(pool) < min(workers, len(queue) + sum(w.task is not None for w in pool)):
                pool.append(start())
            for worker in [w for w in pool if w.task is None and queue]:
                worker.task = queue.popleft()
                try:
                    worker.connection.send(worker.task[1])
                except OSError:  # it died idle: replaced on the next turn
                    lose(worker)
            ready = set(wait([w.connection for w in pool] + [w.process.sentinel for w in pool]))
            for worker in list(pool):
                if worker.connection in ready:
                    try:
                        succeeded, payload = worker.connection.recv()
                    except (EOFError, OSError):
                        lose(worker)
                        continue
                    if not succeeded:
                        raise payload
                    record(payload)
                    worker.task = None
                if worker.process.sentinel in ready and worker in pool:
                    lose(worker)
    finally:
        for worker in pool:
            try:
                worker.connection.send(None)
            except OSError:
                pass
        for worker in pool:
            worker.process.join(timeout=WORKER_EXIT_S)
            if worker.process.is_alive():  # still playing a task after an error: ended
                worker.process.kill()
                worker.process.join()
            worker.connection.close()


def check_ray_address(address: str | None) -> None:
    """Raise ValueError, within about ``RAY_CONNECT_S`` seconds, unless ``address`` (``HOST:PORT`` or
    ``ray://HOST:PORT``; None, "auto" and "local" are not probed) accepts a TCP connection: given an
    address where nothing listens, or a host that does not resolve, ``ray.init`` retries for
    minutes (issue 20, item 3)."""
    if address is None or address in RAY_NAMED_ADDRESSES:
        return
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"address must be HOST:PORT or ray://HOST:PORT (or one of {list(RAY_NAMED_ADDRESSES)}), "
                         f"got {address!r}")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=RAY_CONNECT_S).close()
    except OSError as err:
        raise ValueError(f"no Ray cluster reachable at {address!r} ({str(err) or type(err).__name__}); start one "
                         "with `ray start --head` or give its address") from None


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
