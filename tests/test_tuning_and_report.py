"""The tuning reads the ``validation`` suite only and keeps the best candidate; the paper report is
made of the figures its experiments return (the experiments themselves: their own tests)."""

import pytest

import eval.harness
import eval.report
import handover_gym.suites
from eval.tuning import CANDIDATES, tune


def _stats(success: float, false_release: float) -> dict:
    return {"handover_rate": {"rate": success / 2, "count": 1}, "held_rate": {"rate": success / 2},
            "false_release_rate": {"rate": false_release, "count": 0},
            "missed_handover_rate": {"rate": 1.0 - success}}


def test_tuning_reads_validation_only_and_keeps_the_best_candidate(tmp_path, monkeypatch):
    loaded, evaluated = [], []

    def load_suite(name):
        loaded.append(name)
        return [f"{name}-scenarios"]

    monkeypatch.setattr(handover_gym.suites, "load_suite", load_suite)

    def evaluate(scenarios, names, out_dir, workers):
        evaluated.append(scenarios)
        summary = {}
        for family, values in CANDIDATES.items():
            for i, value in enumerate(values):
                # the first and second candidates tie on success; the second releases falsely less
                success = {0: 0.8, 1: 0.8}.get(i, 0.1 * i)
                summary[f"{family}@{value}"] = _stats(success, 0.1 if i == 1 else 0.3)
        return summary

    monkeypatch.setattr(eval.harness, "evaluate", evaluate)
    result = tune(tmp_path)
    assert loaded == ["validation"] and evaluated == [["validation-scenarios"]]
    for family, values in CANDIDATES.items():
        assert result["chosen"][family] == {"value": values[1], "success_rate": pytest.approx(0.8)}


def test_paper_report_is_made_of_the_measured_figures(tmp_path, monkeypatch):
    release = {name: dict(_stats(0.5, 0.05), episodes=20) for name in eval.report.PAPER_POLICIES}
    release["gmm-bayes"]["handover_rate"]["count"] = 17
    release["gmm-bayes"]["false_release_rate"]["count"] = 1
    monkeypatch.setattr(eval.harness, "evaluate", lambda *args, **kwargs: release)
    monkeypatch.setattr(eval.harness, "summary_markdown", lambda summary: "| the harness's table |")
    monkeypatch.setattr(eval.report, "write_rotation_forces",
                        lambda out: {"max_deviation_from_reference_N": [0.11, 0.22, 0.33], "outcome": {}})
    monkeypatch.setattr(eval.report, "write_rotation_then_pull", lambda out: {
        "outcome": {"status": "handover", "release_time_s": 2.34}, "pull_onset_s": 2.0})
    monkeypatch.setattr(eval.report, "write_fig1", lambda out: {
        "peak_force_position_N": 3.21, "peak_force_effort_N": 1.23, "ratio": 2.61,
        "peak_force_effort_no_feedback_N": 1.87})
    monkeypatch.setattr(eval.report, "run_holding_matrix", lambda seed: {
        "cube": {"push": {"max_displacement_m": 0.0042, "held": True}},
        "prism": {"push": {"max_displacement_m": 0.0123, "held": False}}})
    finger = {"samples_in_contact": 99, "direction_error_median_deg": 12.3, "direction_error_p90_deg": 45.6,
              "magnitude_error_median_rel": -0.07}
    monkeypatch.setattr(eval.report, "write_sensor_report", lambda out: {
        "episodes": 21, "fingers": {"thumb": finger}, "all_fingers": finger})
    summary = eval.report.write_paper_report(tmp_path)
    report = (tmp_path / "report.md").read_text()
    for measured in ("17 handovers out of 20", "1 false releases", "| the harness's table |",
                     "0.11, 0.22, 0.33", "handover, release 2.34 s after a pull starting at 2.0 s",
                     "position control 3.21 N", "effort control 1.23 N", "ratio **2.61**", "(K = 0): 1.87 N",
                     "| cube | 4.2 held |", "| prism | 12.3 LOST |", "Worst displacement 12.3 mm; every object held: False",
                     "Over 21 episodes", "| thumb | 99 | 12.3 | 45.6 | -0.07 |"):
        assert measured in report, measured
    assert summary["paper_suite"]["gmm-bayes"] == {"handovers": 17, "false_releases": 1, "episodes": 20}
    assert summary["holding_all_held"] is False and summary["holding_worst_displacement_m"] == 0.0123
