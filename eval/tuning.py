"""Choosing the baselines' thresholds on the ``validation`` suite (and only there).

Each family's candidates run through the harness on ``validation``; the chosen value maximises the
declared objective (``handover_gym.objective``: the env's return, which prices a handover's
latency; the paper's rule gets the same objective as the learned agents), then the success rate
(handovers plus holds over all episodes), then fewer false releases.  ``handover tune`` prints the table and the choices; the GMM thresholds go
into the shipped model file, the rules' into ``baselines.rules``' defaults (by hand, with the table
in the commit that changes them).  ``clock`` and ``count`` are leak detectors: tuned
like the others so that their best is what is reported.
"""

from __future__ import annotations

from pathlib import Path

from handover_gym.objective import choice_key as objective_choice_key
from handover_gym.outcome import SUCCESS_STATUSES

# Fewer candidates than on v0 (where each family had 4-6): v1's episodes are longer and the
# machine is shared; the clock's span covers the validation suite's pull onsets (0.5-6 s), the
# count's the 1-4 events of an episode.
CANDIDATES = {
    "gmm-bayes": (0.9, 0.99, 0.995),
    "gmm-ml": (0.9, 0.97),
    "threshold": (0.3, 0.45, 0.8),
    "load-share": (0.5, 0.7),
    "clock": (1.5, 2.5, 3.5, 4.5),
    "count": (1, 2, 3),
}


def success_rate(stats: dict) -> float:
    """A candidate's success rate (``SUCCESS_STATUSES``: handovers plus holds over all episodes) in
    its harness summary ``stats``."""
    return sum(stats[f"{status}_rate"]["rate"] for status in SUCCESS_STATUSES)


def choice_key(stats: dict) -> tuple[float, float, float]:
    """What the choice maximises (module docstring): ``handover_gym.objective.choice_key`` of a
    candidate's harness summary ``stats``."""
    return objective_choice_key({"objective": stats["objective"], "success_rate": success_rate(stats),
                                 "false_release_rate": stats["false_release_rate"]["rate"]})


def tune(out_dir: Path, workers: int = 2, suite: str = "validation") -> dict:
    from eval.harness import evaluate
    from handover_gym.suites import load_suite

    names = [f"{family}@{value}" for family, values in CANDIDATES.items() for value in values]
    # by replay: each episode recorded once, every candidate's release played (the full plays' records)
    summary = evaluate(load_suite(suite), names, out_dir, workers=workers, play="replay")
    chosen = {}
    for family, values in CANDIDATES.items():
        best = max(values, key=lambda v: choice_key(summary[f"{family}@{v}"]))
        chosen[family] = {"value": best, "objective": summary[f"{family}@{best}"]["objective"],
                          "success_rate": success_rate(summary[f"{family}@{best}"])}
    return {"chosen": chosen, "summary": {n: {"objective": s["objective"], "success_rate": success_rate(s),
                                              "false_release_rate": s["false_release_rate"]["rate"],
                                              "missed_handover_rate": s["missed_handover_rate"]["rate"]}
                                          for n, s in summary.items()}}
