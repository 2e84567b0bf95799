"""The harness by replay against ``--full-play``, in one process: the 9 policies on a suite's first
episodes, one worker each way, wall and CPU seconds of each, and whether every record is the same
but for its ``wall_s``.  Prints one JSON object.

    MUJOCO_GL=egl .venv/bin/python tools/replay_speedup.py validation 200 OUT
    MUJOCO_GL=egl .venv/bin/python tools/replay_speedup.py test 300 OUT

Each half is ``eval.harness.evaluate`` (what ``handover eval --workers 1`` and, suite by suite,
``handover compare --workers 1 --no-sweep`` run) with ``play="replay"`` then ``play="full"``, into
``OUT/replay`` and ``OUT/full``.  What it measured: docs/harness.md ("The harness by replay").
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from eval.harness import EPISODES_FILE, evaluate
from handover_gym.suites import load_suite

POLICIES = ["gmm-bayes", "gmm-ml", "threshold", "load-share", "never", "classifier", "ppo", "dqn", "recurrent-ppo"]


def records_but_wall_time(out: Path) -> dict:
    """(policy, index) -> the record without ``wall_s``."""
    rows = [json.loads(line) for line in (out / EPISODES_FILE).read_text().splitlines()]
    return {(r["policy"], r["index"]): {k: v for k, v in r.items() if k != "wall_s"} for r in rows}


def main(suite: str, episodes: int, out: Path) -> dict:
    scenarios = load_suite(suite)[:episodes]
    times = {}
    for play in ("replay", "full"):
        wall, cpu = time.perf_counter(), time.process_time()
        evaluate(scenarios, POLICIES, out / play, workers=1, play=play)
        times[play] = {"wall_s": time.perf_counter() - wall, "cpu_s": time.process_time() - cpu}
    replayed, full = records_but_wall_time(out / "replay"), records_but_wall_time(out / "full")
    return {"suite": suite, "episodes": len(scenarios), "policies": POLICIES, "records": len(full),
            "identical_but_wall_s": replayed == full, "differing": [list(k) for k in full if replayed.get(k) != full[k]][:20],
            **times, "speedup_wall": times["full"]["wall_s"] / times["replay"]["wall_s"],
            "speedup_cpu": times["full"]["cpu_s"] / times["replay"]["cpu_s"]}


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1], int(sys.argv[2]), Path(sys.argv[3])), indent=1))
