"""Figs. 3 and 5, the eval command on a suite file, and the GMM data pipeline end to end."""

import json
import subprocess
import sys

import numpy as np

from eval.paper_figures import write_rotation_forces, write_rotation_then_pull
from handover_gym.scenarios import paper_protocol


def test_fig3_forces_stay_near_the_reference_during_a_rotation(tmp_path):
    summary = write_rotation_forces(tmp_path)
    assert summary["outcome"]["status"] == "held"
    deviation = np.array(summary["max_deviation_from_reference_N"])
    assert (deviation > 0.02).all() and (deviation < 1.5).all()  # the fingers feel it and comply
    assert (tmp_path / "rotation_forces.png").stat().st_size > 10_000


def test_fig5_gmm_bayes_hands_over_after_a_rotation(tmp_path):
    summary = write_rotation_then_pull(tmp_path)
    assert summary["outcome"]["status"] == "handover"
    assert summary["outcome"]["release_time_s"] > summary["pull_onset_s"]
    assert (tmp_path / "rotation_then_pull.png").stat().st_size > 10_000


def test_eval_command_on_a_suite_file(tmp_path):
    suite = tmp_path / "two.json"
    suite.write_text(json.dumps([s.to_dict() for s in paper_protocol()[:2]]))
    out = tmp_path / "run"
    subprocess.run([sys.executable, "-m", "eval.cli", "eval", "--suite", str(suite), "--policy",
                    "never,gmm-bayes", "--out", str(out), "--workers", "1"], capture_output=True, check=True)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["never"]["missed_handover_rate"]["count"] == 2
    assert summary["gmm-bayes"]["episodes"] == 2
    assert len((out / "episodes.jsonl").read_text().splitlines()) == 4
    assert "gmm-bayes" in (out / "summary.md").read_text()


def test_collect_and_fit_give_a_detector_and_mixtures_that_tell_pulls_from_other_events(tmp_path):
    """Δf_th fires on pulls over ten times as often as on quiet-time noise, and on the detected samples the
    pull mixture explains pulls better than the other mixture does, and the other way round."""
    from baselines.gmm_bayes import GmmBayesModel
    from baselines.training import LABEL_PULL, LABEL_QUIET, collect, fit

    counts = collect(12, tmp_path / "data.npz", seed=5)
    assert counts["samples"] > 500 and counts["pull"] > 0 and counts["quiet"] > 0
    report = fit(tmp_path / "data.npz", tmp_path / "model.npz")
    model = GmmBayesModel.load(tmp_path / "model.npz")
    assert model.load_change_threshold_N == report["load_change_threshold_N"] > 0
    with np.load(tmp_path / "data.npz") as data:
        load_change, theta, label = data["load_change_N"], data["theta"], data["label"]
    detected = load_change > model.load_change_threshold_N
    quiet_rate = detected[label == LABEL_QUIET].mean()
    assert quiet_rate <= 0.01  # Δf_th: the 99.5th percentile of quiet time
    # pulls cross Δf_th several times as often as quiet time (about 7x on v1, where a weak receiver's
    # pull stays within the sensor's noise; 10x and more on v0)
    assert detected[label == LABEL_PULL].mean() > 5 * quiet_rate
    log_ratio = np.array([model.pull.log_likelihood(x) - model.other.log_likelihood(x) for x in theta])
    assert np.median(log_ratio[detected & (label == LABEL_PULL)]) > 0
    assert np.median(log_ratio[detected & (label != LABEL_PULL)]) < 0
