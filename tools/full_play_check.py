"""Each shipped agent played in full on the selection data, against the figures its decision recorded.

    .venv/bin/python tools/full_play_check.py --out results/full-play-check [--workers 2]

A shipped agent's rule was chosen from labels (``train.replay_selection``, ``train.classifier``):
its decision file holds the validation figures (``handover_gym.objective.rule_figures``) the labels
of the recorded ``validation`` and ``validation-gentle`` episodes gave.  This plays every episode of
both suites anew with each agent (``handover eval --full-play``: no recording, no label, no
snapshot) and computes the same figures from the played outcomes.  Prints one JSON object: per
agent the recorded figures, the played ones, and whether they are equal (every rate, count, the
objective and both latencies exactly).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from eval.compare import FRONTIER_SUITES, read_records
from eval.harness import evaluate
from handover_gym.objective import rule_figures
from handover_gym.suites import load_suite
from train.agent_policy import AGENTS, SB3_ALGOS, read_decision, shipped_path


def recorded_figures(name: str) -> dict:
    """The validation figures the agent's decision recorded for its chosen rule."""
    path = shipped_path(name)
    if name in SB3_ALGOS:
        return read_decision(path, name)["validation"]
    meta = json.loads(path.with_suffix(".json").read_text())
    return meta["validation"][f"{meta['threshold']}x{meta['confirm']}"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    agents = [name for name in AGENTS if shipped_path(name).exists()]
    outcomes = {name: [] for name in agents}
    for suite in FRONTIER_SUITES:
        evaluate(load_suite(suite), agents, args.out / suite, workers=args.workers, play="full")
        for record in sorted(read_records(args.out / suite), key=lambda r: r["index"]):
            outcomes[record["policy"]].append((record["status"], record["latency_s"]))
    result = {}
    for name in agents:
        recorded, played = recorded_figures(name), rule_figures(outcomes[name])
        result[name] = {"episodes": len(outcomes[name]), "equal": recorded == played,
                        "recorded": recorded, "played": played}
    print(json.dumps(result, indent=1))
    return 0 if all(r["equal"] for r in result.values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
