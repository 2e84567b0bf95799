"""``handover record``: a dataset of recorded episodes (``handover_gym.replay``) and its costs."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from handover_gym import replay
from handover_gym.vector import available_cores
from handover_gym.suites import SAMPLER_SUITES, SUITES, load_suite


def _positive(key: str, value) -> None:
    if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
        raise ValueError(f"{key} must be an integer >= 1, got {value!r}")


def _check_clear_of_suites(seed: int, episodes: int) -> None:
    """Refuse env seeds that draw a suite's scenario: a suite's scenarios are the draws of a
    generator seeded with the suite's seed, and the env draws an episode's scenario as the first
    draw of a generator seeded with the episode's seed, so env seed 1001 is ``validation``'s
    first scenario and 2002 ``test``'s (``SAMPLER_SUITES``; the other suites change the sampler):
    a training set recorded from them would hold them."""
    clash = {name: SUITES[name][0] for name in SAMPLER_SUITES if seed <= SUITES[name][0] < seed + episodes}
    if clash:
        raise ValueError(f"seed: seeds {seed}..{seed + episodes - 1} include {sorted(clash.values())}, whose episodes "
                         f"are the first scenarios of the suites {sorted(clash)}; choose seeds clear of them "
                         "(e.g. --seed 100000)")


def record_command(out: Path | str, suite: str | None = None, episodes: int | None = None, seed: int = 0,
                   stride: int = replay.DEFAULT_STRIDE, first: int | None = None, labels: bool = True,
                   workers: int = 1, snapshots: bool = True, progress: bool = False) -> dict:
    """Record ``suite`` (episode i with seed i, as the harness's seed 0 plays it; its ``first``
    episodes only, when given) or ``episodes`` drawn by the env from seeds ``seed``.., into the
    file ``out``, on ``workers`` processes (capped at the cores), without the snapshots when
    ``snapshots`` is False (a training set: observations and labels); returns the dataset's size
    and costs per episode."""
    if (suite is None) == (episodes is None):
        raise ValueError("record: give exactly one of suite or episodes")
    for key, value in (("episodes", episodes), ("first", first), ("stride", stride), ("workers", workers)):
        _positive(key, value)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    if episodes is not None:
        _check_clear_of_suites(seed, episodes)
    if suite is not None:
        scenarios = load_suite(suite)[:first]
        seeds = list(range(len(scenarios)))
    else:
        scenarios, seeds = [None] * episodes, list(range(seed, seed + episodes))
    if not snapshots and not labels:
        raise ValueError("record: without labels the snapshots are what replays a release; keep one of them")
    processes = max(1, min(workers, available_cores()))
    started = time.perf_counter()
    with tqdm(total=len(seeds), unit="episode", disable=not progress) as bar:
        dataset = replay.record(scenarios, seeds, stride=stride, with_labels=labels, workers=processes,
                                keep_snapshots=snapshots, progress=lambda done, total: bar.update(done - bar.n))
    wall_s = time.perf_counter() - started
    size = dataset.save(out)
    n = len(dataset.episodes)
    steps = np.array([e.steps for e in dataset.episodes])
    figures = {"out": str(out), "episodes": n, "steps_total": int(steps.sum()), "steps_median": float(np.median(steps)),
               "stride": stride, "snapshots": snapshots, "workers": processes, "wall_s": wall_s, "bytes": size, "bytes_per_episode": size / n, "bytes_per_step": size / steps.sum(),
               "record_s_per_episode": float(np.mean([e.record_wall_s for e in dataset.episodes])),
               "record_cpu_s_per_episode": float(np.mean([e.record_cpu_s for e in dataset.episodes]))}
    if labels:
        figures["label_s_per_episode"] = float(np.mean([e.labels.wall_s for e in dataset.episodes]))
        figures["label_cpu_s_per_episode"] = float(np.mean([e.labels.cpu_s for e in dataset.episodes]))
        figures["label_plays_per_episode"] = float(np.mean([e.labels.played.sum() for e in dataset.episodes]))
    return figures
