"""The Ray session shared by every Ray backend (the harness's, training's seeds, the Tune sweep).

``ray_session`` joins the cluster at ``address``, or starts a local Ray instance for the run when
``address`` is None (with ``num_cpus`` CPUs, None: all), and shuts down only what it started: a
caller inside an already initialised Ray (a driver script, a Tune trial) keeps its session.
"""

from __future__ import annotations

from contextlib import contextmanager


@contextmanager
def ray_session(address: str | None = None, num_cpus: int | None = None):
    """Yields the ``ray`` module with a session open; Ray missing is a ValueError saying how to install it."""
    try:
        import ray
    except ImportError:
        raise ValueError("backend 'ray' needs Ray: pip install -e \".[distributed]\"") from None
    started_here = not ray.is_initialized()
    if started_here:
        ray.init(address=address, num_cpus=num_cpus if address is None else None, include_dashboard=False,
                 log_to_driver=False, configure_logging=False)
    try:
        yield ray
    finally:
        if started_here:
            ray.shutdown()


def training_cpus(ray, n_workers: int | None) -> int:
    """CPUs one training run reserves: one per process of its batched vector env (``n_workers``;
    None counts as 2, the batched env's default on this project's 2-core machines), of which the
    run's own process is one, stepping a block between its learner's updates; at most the
    cluster's CPUs."""
    return min(n_workers or 2, int(ray.cluster_resources().get("CPU", 1)))
