"""The tuning reads the ``validation`` suite only and keeps the best candidate; the paper report is
made of the JSON files its experiments write (the experiments themselves: their own tests)."""

import json

import pytest

import eval.harness
import eval.paper.report
import handover_gym.suites
from eval.tuning import CANDIDATES, tune


def _stats(success: float, false_release: float, objective: float) -> dict:
    return {"handover_rate": {"rate": success / 2, "count": 1}, "held_rate": {"rate": success / 2},
            "false_release_rate": {"rate": false_release, "count": 0},
            "missed_handover_rate": {"rate": 1.0 - success}, "objective": objective}


def test_tuning_reads_validation_only_and_keeps_the_candidate_of_the_best_objective(tmp_path, monkeypatch):
    """The declared objective first (a later, more successful candidate loses to a prompter one),
    then success, then fewer false releases."""
    loaded, evaluated = [], []

    def load_suite(name):
        loaded.append(name)
        return [f"{name}-scenarios"]

    monkeypatch.setattr(handover_gym.suites, "load_suite", load_suite)

    def evaluate(scenarios, names, out_dir, workers, play):
        evaluated.append((scenarios, play))
        summary = {}
        for family, values in CANDIDATES.items():
            for i, value in enumerate(values):
                # the first succeeds more but is worth less (late); the third ties the second on the
                # objective and success, with more false releases; the rest are worse
                summary[f"{family}@{value}"] = {0: _stats(0.9, 0.05, 0.5), 1: _stats(0.8, 0.1, 0.6),
                                                2: _stats(0.8, 0.3, 0.6)}.get(i, _stats(0.1, 0.3, 0.1 * i - 1))
        return summary

    monkeypatch.setattr(eval.harness, "evaluate", evaluate)
    result = tune(tmp_path)
    assert loaded == ["validation"] and evaluated == [(["validation-scenarios"], "replay")]  # by replay
    for family, values in CANDIDATES.items():
        assert result["chosen"][family] == {"value": values[1], "objective": 0.6, "success_rate": pytest.approx(0.8)}


def _write(out, name, content):
    def writer(out_dir, version):
        assert version == 3  # every experiment of the report runs on the latest world by default
        (out_dir / name).write_text(json.dumps(content))
        return content
    return writer


WORLD = "world v2 (PersonV2 receiver, BioTac shear model skin_stretch)"


def test_paper_report_is_made_of_the_figures_json_files(tmp_path, monkeypatch):
    """Every number of the report is read from the JSON file its figure wrote: Fig. 5's sentence
    gives the release time and the latency (``latency_s``), never the release time as the latency;
    the holding and BioTac sections name the world they ran on."""
    release = {name: dict(_stats(0.5, 0.05, 0.2), episodes=20) for name in eval.paper.report.PAPER_POLICIES}
    release["gmm-bayes"]["handover_rate"]["count"] = 17
    release["gmm-bayes"]["false_release_rate"]["count"] = 1
    monkeypatch.setattr(eval.harness, "evaluate", lambda *args, **kwargs: release)
    monkeypatch.setattr(eval.harness, "summary_markdown", lambda summary: "| the harness's table |")
    monkeypatch.setattr(eval.paper.report, "write_rotation_forces", _write(tmp_path, "rotation_forces.json", {
        "max_deviation_from_reference_N": [0.11, 0.22, 0.33], "outcome": {}, "caption": "Fig. 3's caption."}))
    monkeypatch.setattr(eval.paper.report, "write_rotation_then_pull", _write(tmp_path, "rotation_then_pull.json", {
        "outcome": {"status": "handover", "release_time_s": 2.34, "latency_s": 0.34, "person_load_share": 0.87},
        "release_time_s": 2.34, "latency_s": 0.34, "pull_onset_s": 2.0, "caption": "Fig. 5's caption."}))
    monkeypatch.setattr(eval.paper.report, "write_fig1", _write(tmp_path, "position_vs_effort.json", {
        "peak_force_position_N": 3.21, "peak_force_effort_N": 1.23, "ratio": 2.61,
        "peak_force_effort_no_feedback_N": 1.87, "shear_model": "skin_stretch", "version": 2}))
    monkeypatch.setattr(eval.paper.report, "write_holding", _write(tmp_path, "holding.json", {
        "world": WORLD, "episode_s": 4.0, "force_N": 2.0, "torque_Nm": 0.05, "event_span_s": [0.5, 1.5],
        "results": {"cube": {"push": {"max_displacement_m": 0.0042, "held": True}},
                    "prism": {"push": {"max_displacement_m": 0.0123, "held": False}}},
        "worst_displacement_m": 0.0123, "all_held": False}))
    finger = {"samples_in_contact": 99, "direction_error_median_deg": 12.3, "direction_error_p90_deg": 45.6,
              "magnitude_error_median_rel": -0.07}
    monkeypatch.setattr(eval.paper.report, "write_sensor_report", _write(tmp_path, "sensor_report.json", {
        "world": WORLD, "shear_model": "skin_stretch", "episodes": 21, "fingers": {"thumb": finger},
        "all_fingers": finger}))
    summary = eval.paper.report.write_paper_report(tmp_path)
    report = (tmp_path / "report.md").read_text()
    for measured in ("17 handovers out of 20", "1 false releases", "| the harness's table |",
                     "0.11, 0.22, 0.33", "*Fig. 3's caption.*", "*Fig. 5's caption.*",
                     "handover; GMM–Bayes released at 2.34 s, 0.34 s after the pull's onset at 2.00 s",
                     "carried 0.87 of the object's weight",
                     "position control 3.21 N", "effort control 1.23 N", "ratio **2.61**", "(K = 0): 1.87 N",
                     "| cube | 4.2 held |", "| prism | 12.3 LOST |", "Worst displacement 12.3 mm; every object held: False",
                     "Over 21 episodes", "| thumb | 99 | 12.3 | 45.6 | -0.07 |"):
        assert measured in report, measured
    assert report.count(WORLD) >= 3  # the report's head, the holding table, the BioTac section
    assert "2.34 s after" not in report
    assert summary["paper_suite"]["gmm-bayes"] == {"handovers": 17, "false_releases": 1, "episodes": 20}
    assert summary["holding_all_held"] is False and summary["holding_worst_displacement_m"] == 0.0123
