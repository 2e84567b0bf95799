"""Each shipped agent played in full on ``validation``, against its replay figures from the recording's labels.

    .venv/bin/python tools/full_play_check.py --recording recordings/validation-v3.h5 --out results/full-play-check
    .venv/bin/python tools/full_play_check.py ... --agents classifier   # only the agents named

A shipped agent's rule was chosen from labels (``train.replay_selection``, ``train.classifier``):
its outcome on each recorded ``validation`` episode is the exact label at its release step
(``eval.labelled``).  This plays every episode of the suite anew with each agent (``handover eval
--full-play``: no recording, no label, no snapshot) and compares episode by episode: status and
latency.  Prints one JSON object: per agent the figures of both (``rule_figures``), the episodes
that differ (none expected), and whether they are equal.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from eval.compare import read_records
from eval.harness import evaluate
from eval.labelled import labelled_records
from handover_gym.objective import rule_figures
from handover_gym.replay import recording_file
from handover_gym.suites import load_suite
from train.agent_policy import AGENTS, shipped_path


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--recording", type=Path, required=True, help="a labelled recording of validation")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--agents", default=None, help="comma-separated shipped agents to check (default: every one)")
    args = parser.parse_args()
    shipped = [name for name in AGENTS if shipped_path(name).exists()]
    agents = shipped if args.agents is None else args.agents.split(",")
    if not set(agents) <= set(shipped):
        raise SystemExit(f"--agents: each must be one of the shipped agents {shipped}, got {args.agents!r}")
    episodes = recording_file.load(args.recording).episodes
    evaluate(load_suite("validation")[:len(episodes)], agents, args.out, workers=args.workers, play="full")
    played = {}
    for record in read_records(args.out):
        played.setdefault(record["policy"], {})[record["index"]] = (record["status"], record["latency_s"])
    result = {}
    for name in agents:
        replayed = {r["index"]: (r["status"], r["latency_s"]) for r in labelled_records(episodes, name)}
        differ = sorted(i for i in replayed if replayed[i] != played[name].get(i))
        result[name] = {"episodes": len(replayed), "equal": not differ and len(played[name]) == len(replayed),
                        "differ": differ, "replay": rule_figures([replayed[i] for i in sorted(replayed)]),
                        "full_play": rule_figures([played[name][i] for i in sorted(played[name])])}
    print(json.dumps(result, indent=1))
    return 0 if all(r["equal"] for r in result.values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
