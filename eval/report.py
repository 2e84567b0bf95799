"""The main job's report (``handover paper``): the paper experiment, as Markdown with its figures.

In order: the release experiment of Sec. III-B (GMM–Bayes, its maximum-likelihood variant, the
rule baselines and the shipped learned agents on the ``paper`` suite, through the evaluation
harness, the agents tested against GMM–Bayes on the same episodes), Figs. 3 and 5 (rotation;
rotation then pull), Fig. 1 (position versus effort control), the holding experiment of Sec. III-A
(each paper object held by the effort controller, fed by the BioTac estimate, through each non-pull
perturbation type) and the BioTac estimator's errors (Sec. II-B).  Every figure in the report is one
these experiments return; nothing in it is typed by hand.
"""

from __future__ import annotations

import json
from pathlib import Path

from eval.fig1 import write_fig1
from eval.paper_figures import write_rotation_forces, write_rotation_then_pull
from eval.holding import HOLDING_FORCE_N, HOLDING_TORQUE_NM, run_holding_matrix
from eval.sensor_report import write_sensor_report


PAPER_POLICIES = ("gmm-bayes", "gmm-ml", "gmm-bayes-k4", "threshold", "load-share", "clock", "count", "never")


def shipped_agents() -> list[str]:
    """The learned agents shipped in ``train/agents/`` (played as they are: no training here)."""
    from train.agents import AGENTS, shipped_path

    return [name for name in AGENTS if shipped_path(name).exists()]


def _learned_lines(release: dict, run_dir: Path) -> list[str]:
    """The shipped agents against GMM–Bayes on the same ``paper`` episodes (exact McNemar on success)."""
    from eval.compare import mcnemar_exact, read_records

    agents = [name for name in shipped_agents() if name in release]
    if not agents:
        return []
    records = read_records(run_dir)
    lines = ["### The shipped learned agents on the same episodes", "",
             "| agent | handovers | false releases | drops | success vs GMM–Bayes (agent only : GMM only, exact McNemar p) |",
             "| --- | --- | --- | --- | --- |"]
    for name in agents:
        st, test = release[name], mcnemar_exact(records, name)["success"]
        lines.append(f"| {name} | {st['handover_rate']['count']} | {st['false_release_rate']['count']} | "
                     f"{st['drop_rate']['count']} | {test['policy_only']} : {test['reference_only']}, p = {test['p']:.3g} |")
    return lines + ["", "On the held-out suites: `handover compare --out DIR`.", ""]


def write_paper_report(out_dir: Path, workers: int = 2) -> dict:
    from baselines.gmm_bayes import load_model
    from eval.harness import evaluate, summary_markdown
    from handover_gym.suites import load_suite

    out_dir.mkdir(parents=True, exist_ok=True)
    policies = list(PAPER_POLICIES) + shipped_agents()
    release = evaluate(load_suite("paper"), policies, out_dir / "eval-paper", workers=workers)
    fig3 = write_rotation_forces(out_dir)
    fig5 = write_rotation_then_pull(out_dir)
    fig1 = write_fig1(out_dir)
    holding = run_holding_matrix(seed=0)
    sensor = write_sensor_report(out_dir)
    (out_dir / "holding.json").write_text(json.dumps(holding, indent=2) + "\n")
    events = list(next(iter(holding.values())).keys())
    model = load_model()
    gmm = release["gmm-bayes"]
    lines = [
        "# handover_gym: the paper experiment",
        "",
        "## Sec. III-B: release on pulls only (the `paper` suite: 4 perturbation types x 5 trials, each then a pull)",
        "",
        f"GMM–Bayes (Algorithm 1): **{gmm['handover_rate']['count']} handovers out of {gmm['episodes']}**, "
        f"{gmm['false_release_rate']['count']} false releases (the paper: 20 of 20, none).  Mixtures: "
        f"K = {model.pull.n_components} (pull) and {model.other.n_components} (other), chosen by BIC (the paper: 4 "
        f"and 5); Δf_th = {model.load_change_threshold_N:.3f} N; th = {model.posterior_threshold} "
        f"(maximum-likelihood variant: {model.ml_threshold}), thresholds chosen on `validation`.",
        "",
        summary_markdown(release),
        "",
        *_learned_lines(release, out_dir / "eval-paper"),
        "## Fig. 3: base-frame forces during a clockwise rotation",
        "",
        "![Fig. 3](rotation_forces.png)",
        "",
        "Largest deviation from the reference during the rotation, per finger (N): "
        + ", ".join(f"{v:.2f}" for v in fig3["max_deviation_from_reference_N"]) + ".",
        "",
        "## Fig. 5: fingertip-frame forces, rotation then pull (GMM–Bayes)",
        "",
        "![Fig. 5](rotation_then_pull.png)",
        "",
        f"Outcome: {fig5['outcome']['status']}, release {fig5['outcome']['release_time_s']} s after a pull "
        f"starting at {fig5['pull_onset_s']} s.",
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
    return {"paper_suite": {name: {"handovers": st["handover_rate"]["count"],
                                   "false_releases": st["false_release_rate"]["count"], "episodes": st["episodes"]}
                            for name, st in release.items()},
            "fig1": fig1, "fig5": fig5["outcome"], "holding_worst_displacement_m": float(worst),
            "holding_all_held": bool(held), "sensor": sensor["all_fingers"], "report": str(out_dir / "report.md")}
