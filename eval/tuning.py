"""Choosing the baselines' thresholds on the ``validation`` suite (and only there).

Each family's candidates run through the harness on ``validation``; the chosen value maximises the
success rate (handovers plus holds over all episodes: every other status is a failure), ties going
to fewer false releases.  ``handover tune`` prints the table and the choices; the GMM thresholds go
into the shipped model file, the rules' into ``baselines.rules``' defaults (by hand, with the table
in the commit that changes them).
"""

from __future__ import annotations

from pathlib import Path

CANDIDATES = {
    "gmm-bayes": (0.5, 0.7, 0.9, 0.97, 0.99, 0.995),
    "gmm-ml": (0.5, 0.7, 0.9, 0.97, 0.99, 0.995),
    "threshold": (0.3, 0.45, 0.6, 0.8, 1.0, 1.3),
    "load-share": (0.3, 0.45, 0.6, 0.75),
}


def success(stats: dict) -> tuple[float, float]:
    return (stats["handover_rate"]["rate"] + stats["held_rate"]["rate"], -stats["false_release_rate"]["rate"])


def tune(out_dir: Path, workers: int = 2, suite: str = "validation") -> dict:
    from eval.harness import evaluate
    from handover_gym.suites import load_suite

    names = [f"{family}@{value}" for family, values in CANDIDATES.items() for value in values]
    summary = evaluate(load_suite(suite), names, out_dir, workers=workers)
    chosen = {}
    for family, values in CANDIDATES.items():
        best = max(values, key=lambda v: success(summary[f"{family}@{v}"]))
        chosen[family] = {"value": best, "success_rate": success(summary[f"{family}@{best}"])[0]}
    return {"chosen": chosen, "summary": {n: {"success_rate": success(s)[0],
                                              "false_release_rate": s["false_release_rate"]["rate"],
                                              "missed_handover_rate": s["missed_handover_rate"]["rate"]}
                                          for n, s in summary.items()}}
