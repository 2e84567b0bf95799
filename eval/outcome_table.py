"""The closing table of issue 9: every policy's outcomes on several suites, drops by cause.

``python -m eval.outcome_table SUITE=DIR [SUITE=DIR ...]`` reads each harness output directory's
``episodes.jsonl`` (``handover eval --out DIR``) and prints one Markdown row per (suite, policy):
handover, held, false release and the two drop causes in % of the episodes, missed handover in %
of the episodes with a pull, and the handovers' median latency.  The harness's ``summary.md`` has
the same rates with their intervals, but not the drop's cause.
"""

from __future__ import annotations

import collections
import json
import statistics
import sys
from pathlib import Path

HEADER = ("| suite | policy | episodes (with pull) | handover % | held % | false release % | "
          "drop, released early % | drop, grasp failed % | missed % of pulls | latency median (s) |\n"
          "|---|---|---|---|---|---|---|---|---|---|")


def rows(suite: str, out_dir: Path) -> list[str]:
    by_policy: dict[str, list[dict]] = collections.defaultdict(list)
    for line in (out_dir / "episodes.jsonl").read_text().splitlines():
        record = json.loads(line)
        by_policy[record["policy"]].append(record)
    lines = []
    for policy, records in by_policy.items():
        n, n_pull = len(records), sum(r["has_pull"] for r in records)
        status = collections.Counter(r["status"] for r in records)
        cause = collections.Counter(r.get("drop_cause") for r in records if r["status"] == "drop")
        latency = [r["latency_s"] for r in records if r["status"] == "handover"]

        def pct(k: int, of: int = n) -> str:
            return f"{100 * k / of:.1f}" if of else "n/a"

        lines.append(f"| {suite} | {policy} | {n} ({n_pull}) | {pct(status['handover'])} | {pct(status['held'])} | "
                     f"{pct(status['false_release'])} | {pct(cause['released_early'])} | "
                     f"{pct(cause['grasp_failed'])} | {pct(status['missed_handover'], n_pull)} | "
                     f"{f'{statistics.median(latency):.2f}' if latency else 'n/a'} |")
    return lines


def main(argv: list[str]) -> None:
    print(HEADER)
    for arg in argv:
        suite, _, out_dir = arg.partition("=")
        if not out_dir:
            raise SystemExit(f"expected SUITE=DIR, got {arg!r}")
        print("\n".join(rows(suite, Path(out_dir))))


if __name__ == "__main__":
    main(sys.argv[1:])
