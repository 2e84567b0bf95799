"""The main job's report: what the paper experiment gives today, as Markdown with its figures.

Until the evaluation harness exists, the paper experiment is Fig. 1 (position versus effort
control) and the holding experiment of Sec. III-A: each paper object held by the effort controller
through each non-pull perturbation type.  The report lists the measured figures; nothing in it is
typed by hand.
"""

from __future__ import annotations

import json
from pathlib import Path

from handover_gym.fig1 import write_fig1
from handover_gym.holding import HOLDING_FORCE_N, HOLDING_TORQUE_NM, run_holding_matrix


def write_paper_report(out_dir: Path) -> dict:
    out_dir.mkdir(parents=True, exist_ok=True)
    fig1 = write_fig1(out_dir)
    holding = run_holding_matrix(seed=0)
    (out_dir / "holding.json").write_text(json.dumps(holding, indent=2) + "\n")
    events = list(next(iter(holding.values())).keys())
    lines = [
        "# handover_gym: the paper experiment",
        "",
        "## Fig. 1: position versus effort control",
        "",
        "![Fig. 1](position_vs_effort.png)",
        "",
        f"Peak first-finger force: position control {fig1['peak_force_position_N']:.2f} N, "
        f"effort control {fig1['peak_force_effort_N']:.2f} N, ratio **{fig1['ratio']:.2f}** "
        "(the paper: more than twice).  Effort control without the paper's feedback term (K = 0): "
        f"{fig1['peak_force_effort_no_feedback_N']:.2f} N.",
        "",
        "## Sec. III-A: holding through perturbations (effort controller, ground-truth forces)",
        "",
        f"Each cell: largest object displacement (mm) over a 4 s episode with one event of "
        f"{HOLDING_FORCE_N} N (or {HOLDING_TORQUE_NM} N·m) from 0.5 s to 1.5 s, and whether the "
        "object was still held at the end.",
        "",
        "| object | " + " | ".join(events) + " |",
        "| --- |" + " --- |" * len(events),
    ]
    for shape, row in holding.items():
        cells = [f"{1000 * r['max_displacement_m']:.1f} {'held' if r['held'] else 'LOST'}" for r in row.values()]
        lines.append(f"| {shape} | " + " | ".join(cells) + " |")
    worst = max(r["max_displacement_m"] for row in holding.values() for r in row.values())
    held = all(r["held"] for row in holding.values() for r in row.values())
    lines += ["", f"Worst displacement {1000 * worst:.1f} mm; every object held: {held}.", ""]
    (out_dir / "report.md").write_text("\n".join(lines))
    return {"fig1": fig1, "holding_worst_displacement_m": float(worst), "holding_all_held": bool(held),
            "report": str(out_dir / "report.md")}
