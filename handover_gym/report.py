"""The main job's report: what the paper experiment gives today, as Markdown with its figures.

Until the evaluation harness exists, the paper experiment is Fig. 1 (position versus effort
control), the holding experiment of Sec. III-A (each paper object held by the effort controller,
fed by the BioTac estimate, through each non-pull perturbation type) and the BioTac estimator's
errors (Sec. II-B).  The report lists the measured figures; nothing in it is
typed by hand.
"""

from __future__ import annotations

import json
from pathlib import Path

from handover_gym.fig1 import write_fig1
from handover_gym.holding import HOLDING_FORCE_N, HOLDING_TORQUE_NM, run_holding_matrix
from handover_gym.sensor_report import write_sensor_report


def write_paper_report(out_dir: Path) -> dict:
    out_dir.mkdir(parents=True, exist_ok=True)
    fig1 = write_fig1(out_dir)
    holding = run_holding_matrix(seed=0)
    sensor = write_sensor_report(out_dir)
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
        "## Sec. III-A: holding through perturbations (effort controller fed by the BioTac estimate)",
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
    lines += [
        "## Sec. II-B: the BioTac estimate (Eq. 1-2) against the true contact force",
        "",
        f"Over {sensor['episodes']} episodes (the paper objects, every perturbation type and a pull), "
        "samples in contact:",
        "",
        "| finger | samples | direction error median (deg) | 90th percentile (deg) | magnitude error median |",
        "| --- | --- | --- | --- | --- |",
    ]
    for finger, st in sensor["fingers"].items():
        lines.append(f"| {finger} | {st['samples_in_contact']} | {st['direction_error_median_deg']:.1f} | "
                     f"{st['direction_error_p90_deg']:.1f} | {st['magnitude_error_median_rel']:+.2f} |")
    lines += ["", "![BioTac estimate vs truth](sensor_estimate_vs_truth.png)", ""]
    (out_dir / "report.md").write_text("\n".join(lines))
    return {"fig1": fig1, "holding_worst_displacement_m": float(worst), "holding_all_held": bool(held),
            "sensor": sensor["all_fingers"], "report": str(out_dir / "report.md")}
