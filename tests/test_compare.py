"""``handover compare``: paired McNemar, the false-release breakdown, the report, arguments checked
before anything is played; and the training figures (learning curves, rliable's IQM)."""

import json
import re

import numpy as np
import pytest

from eval.compare import compare, event_at_release, paired_tests
from handover_gym.suites import load_suite


def _record(policy, index, status, release_time_s=None, scenario=None):
    return {"policy": policy, "index": index, "status": status, "release_time_s": release_time_s,
            "scenario": scenario}


def test_mcnemar_counts_only_discordant_pairs_and_is_exact():
    # success: the policy wins 9 pairs, loses 1, 5 pairs agree; exact two-sided p = 2 * P(X <= 1 | 10, 1/2)
    records = []
    for i in range(15):
        mine = "handover" if i < 9 or i >= 10 else "missed_handover"
        theirs = "handover" if i >= 9 else "missed_handover"
        records += [_record("agent", i, mine), _record("gmm-bayes", i, theirs)]
    tests = paired_tests(records, "agent")
    assert (tests["success"]["policy_only"], tests["success"]["reference_only"]) == (9, 1)
    assert tests["success"]["p"] == pytest.approx(2 * 11 / 2 ** 10)
    assert tests["drop"] == {"policy_only": 0, "reference_only": 0, "p": 1.0}


def test_mcnemar_success_is_a_handover_or_a_held_and_each_failure_is_paired_too():
    # (agent, gmm-bayes) per episode; success is handover or held (handover_gym.outcome.SUCCESS_STATUSES)
    pairs = [("held", "false_release")] * 4 + [("drop", "held"), ("handover", "drop"), ("held", "held")]
    records = [r for i, (mine, theirs) in enumerate(pairs)
               for r in (_record("agent", i, mine), _record("gmm-bayes", i, theirs))]
    tests = paired_tests(records, "agent")
    assert tests["success"] == {"policy_only": 5, "reference_only": 1, "p": pytest.approx(2 * 7 / 2 ** 6)}
    assert tests["false_release"] == {"policy_only": 0, "reference_only": 4, "p": pytest.approx(2 / 2 ** 4)}
    assert tests["drop"] == {"policy_only": 1, "reference_only": 1, "p": 1.0}


def test_false_release_is_attributed_to_the_event_in_progress():
    scenario = next(s for s in load_suite("paper") if s.events)
    event = scenario.events[0]
    record = _record("x", 0, "false_release", event.start + event.duration / 2, scenario.to_dict())
    assert event_at_release(record) == event.type
    record["release_time_s"] = 0.0 if event.start > 0 else event.end + 1e-3
    assert event.type not in event_at_release(record).split("+")


def test_false_releases_without_a_pull_count_only_the_no_pull_episodes():
    from eval.compare import false_release_without_pull

    records = [{**_record("agent", i, status), "has_pull": pull} for i, (status, pull) in enumerate(
        [("false_release", False), ("held", False), ("held", False), ("false_release", True), ("handover", True)])]
    rate = false_release_without_pull(records, "agent")
    assert (rate["count"], rate["rate"]) == (1, pytest.approx(1 / 3))
    assert false_release_without_pull(records[3:], "agent")["rate"] is None  # no episode without a pull


def test_compare_writes_the_report(tmp_path):
    result = compare(tmp_path, ["never", "threshold", "gmm-bayes"], suites=("paper",), episodes=2, workers=1,
                     sweep=False)
    assert result["suites"] == ["paper"]
    report = (tmp_path / "comparison.md").read_text()
    assert "### paper" in report
    assert set(result["mcnemar"]["paper"]) == {"never", "threshold"}
    assert json.loads((tmp_path / "comparison.json").read_text())["summaries"]["paper"]["never"]["episodes"] == 2


def test_iqm_and_learning_curves(tmp_path):
    from train.curves import iqm_intervals, plot_learning_curves

    scores = {"a": np.array([0.1, 0.2, 0.3, 0.4, 0.9, 1.0, 0.0, 0.5])}
    iqm = iqm_intervals(scores)["a"]
    assert iqm["iqm"] == pytest.approx(np.mean(np.sort(scores["a"])[2:6]))  # the middle half
    assert iqm["ci95"][0] < iqm["iqm"] < iqm["ci95"][1] and iqm["runs"] == 8
    for seed in (0, 1):
        run = tmp_path / "ppo" / f"seed-{seed}"
        run.mkdir(parents=True)
        (run / "evaluations.jsonl").write_text("".join(
            json.dumps({"timesteps": t, "success_rate": 0.3 + 0.1 * seed + t / 1e5}) + "\n" for t in (1000, 2000)))
    table = plot_learning_curves({"ppo": tmp_path / "ppo"}, tmp_path / "curves.png")
    assert table["ppo"]["seed-1"] == [[1000, pytest.approx(0.41)], [2000, pytest.approx(0.42)]]
    assert (tmp_path / "curves.png").stat().st_size > 1000


def test_frontier_figure_draws_curves_with_the_choice_and_points(tmp_path):
    from eval.compare import plot_frontier

    frontiers = {"threshold": {"curve": [(0.3, 80.0, 0.4), (0.5, 90.0, 1.0)], "chosen": (0.5, 90.0)},
                 "ppo": {"curve": [(0.2 + 0.01 * k, 50.0 + k, k) for k in range(40)], "chosen": None}}
    plot_frontier(frontiers, {"oracle": (0.27, 99.0), "never": (1.0, 40.0)}, tmp_path / "frontier.png")
    assert (tmp_path / "frontier.png").stat().st_size > 1000


def test_agent_frontier_reads_every_candidate_and_the_choice(tmp_path, monkeypatch):
    """The learned agents' curves are their decision files' candidates (success against median
    latency), the chosen threshold marked; a rule without a handover is no point; a decision file
    without latencies (chosen before the objective) is refused naming it."""
    import eval.compare as compare_module
    import train.agent_policy as agent_policy

    def figures(success, latency):
        return {"objective": 0.0, "success_rate": success, "false_release_rate": 0.0, "drop_rate": 0.0,
                "missed_rate": 0.0, "latency_median_s": latency, "latency_p90_s": latency, "statuses": {}}

    zip_path = tmp_path / "ppo.zip"
    zip_path.write_bytes(b"model")
    decision = {"algo": "ppo", "threshold": 0.8, "candidates": {"0.5": figures(0.7, 0.3), "0.8": figures(0.9, 0.5),
                                                                 "0.99": figures(0.4, None)}}
    (tmp_path / "ppo.decision.json").write_text(json.dumps(decision))
    monkeypatch.setattr(compare_module, "shipped_path", lambda name: tmp_path / f"{name}.zip")
    monkeypatch.setattr(agent_policy, "read_decision", lambda path, algo: json.loads(
        (tmp_path / f"{algo}.decision.json").read_text()))
    drawn = compare_module.agent_frontier("ppo")
    assert drawn == {"curve": [(0.3, 70.0, 0.5), (0.5, 90.0, 0.8)], "chosen": (0.5, 90.0)}
    del decision["candidates"]["0.8"]["latency_median_s"]
    (tmp_path / "ppo.decision.json").write_text(json.dumps(decision))
    with pytest.raises(ValueError, match="ppo.zip: its decision holds no latency"):
        compare_module.agent_frontier("ppo")


def test_episode_caps_per_suite():
    from eval.compare import ALL_SUITES, _suite, parse_episodes

    assert parse_episodes(None) == {} and parse_episodes("100") == {ALL_SUITES: 100}
    caps = parse_episodes("100,test=1000,paper=3")
    assert caps == {ALL_SUITES: 100, "test": 1000, "paper": 3}
    assert (len(_suite("test", caps)), len(_suite("paper", caps)), len(_suite("receivers", caps))) == (1000, 3, 100)
    assert len(_suite("receivers", parse_episodes("paper=3"))) == 200  # not named, no default: whole
    for bad in ("0", "-5", "x", "tset=10", "test=", "test=1.5"):
        with pytest.raises(ValueError, match="episodes"):
            parse_episodes(bad)


def test_distance_to_targets_doubles_the_bounds_on_holdout_objects():
    from eval.compare import distance_to_targets, target_table

    def entry(fr, drop, missed):
        return {"false_release_rate": {"rate": fr}, "drop_rate": {"rate": drop}, "missed_handover_rate": {"rate": missed}}

    summaries = {"test": {"a": entry(0.015, 0.0, None)}, "holdout-objects": {"a": entry(0.015, 0.03, 0.03)}}
    targets = distance_to_targets(summaries, ["a"])["a"]
    assert [v["met"] for v in targets["test"].values()] == [False, True, True]  # 1.5 > 1; 0 <= 1; no pull: 0
    assert [v["met"] for v in targets["holdout-objects"].values()] == [True, False, True]  # bounds 2, 2, 4
    assert targets["holdout-objects"]["missed_handover_rate"]["bound"] == 4.0
    assert "| a | 1.5 | **0.0** | **0.0** | **1.5** | 3.0 | **3.0** |" in target_table({"a": targets})


def test_frontier_plays_the_sweeps_and_the_oracle_on_the_selection_episodes(tmp_path):
    from eval.compare import FRONTIER_SUITES, SWEEPS, _frontier_point, read_records
    from eval.harness import summarize_by_policy

    result = compare(tmp_path, ["never", "gmm-bayes"], suites=("paper",), episodes=3, workers=1, figure_episodes=1)
    drawn = result["frontier"]
    assert drawn["episodes"] == len(FRONTIER_SUITES) and drawn["suites"] == list(FRONTIER_SUITES)
    sweep = read_records(tmp_path / "sweep-validation")
    names = [f"gmm-bayes@{v}" for v in SWEEPS["gmm-bayes"]] + ["gmm-bayes", "oracle", "never"]
    assert sorted({r["policy"] for r in sweep}) == sorted(names) and len(sweep) == len(FRONTIER_SUITES) * len(names)
    played = summarize_by_policy(sweep, names)
    assert drawn["frontiers"]["gmm-bayes"]["chosen"] == _frontier_point(played["gmm-bayes"])
    assert set(drawn["points"]) <= {"oracle", "never"} and "oracle" in drawn["points"]  # never hands nothing over
    assert drawn["points"]["oracle"] == _frontier_point(played["oracle"])
    assert (tmp_path / "frontier.png").exists() and "frontier.png" in (tmp_path / "comparison.md").read_text()


@pytest.mark.parametrize("argv, message", [
    (["--suites", "papr"], r"suites must be among \['paper', .*got \['papr'\]"),
    (["--suites", "paper,papr"], r"suites must be among \['paper', .*got \['papr'\]"),  # not paper alone
    (["--suites", "paper", "--figure-episodes", "-1"], r"figure_episodes must be an integer >= 1 .*got -1"),
    (["--suites", "paper", "--figure-episodes", "0"], r"figure_episodes must be an integer >= 1 .*got 0"),
    (["--suites", "paper", "--runs", "/no/such/run"], r"runs: /no/such/run is not a directory"),
    (["--suites", "paper", "--workers", "0"], r"workers must be an integer >= 1, got 0"),
])
def test_compare_checks_every_argument_before_playing_anything(tmp_path, capsys, argv, message):
    from eval.cli import main

    out = tmp_path / "cmp"
    assert main(["compare", "--out", str(out), "--policy", "never", "--episodes", "1"] + argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and re.search(message, err), err
    assert not out.exists()  # nothing played, nothing written


def test_two_runs_with_one_basename_get_a_row_each(tmp_path, monkeypatch):
    from eval import compare as compare_module

    for parent, success in (("x1", 0.25), ("x2", 0.75)):
        run = tmp_path / parent / "run"
        run.mkdir(parents=True)
        (run / "evaluations.jsonl").write_text(json.dumps({"timesteps": 1000, "success_rate": success}) + "\n")
        (run / "train.json").write_text(json.dumps({"algo": "ppo"}))
        (run / "best.zip").write_bytes(b"")
    labels = compare_module.check_runs([tmp_path / "x1" / "run", tmp_path / "x2" / "run"])
    assert list(labels) == ["x1/run", "x2/run"]
    played = {}

    def fake_evaluate(scenarios, names, out_dir, workers):  # no agent to load: success from the path
        played[out_dir.name] = names
        return {n: {"handover_rate": {"count": 1 if "x2" in n else 0}, "held_rate": {"count": 0}, "episodes": 1}
                for n in names}

    monkeypatch.setattr(compare_module, "evaluate", fake_evaluate)
    (tmp_path / "cmp").mkdir()
    seeds = compare_module.seed_figures(tmp_path / "cmp", labels, 1, 1)
    assert seeds["per_seed_success"] == {"x1/run": {"run": 0.0}, "x2/run": {"run": 1.0}}
    assert set(seeds["iqm"]) == {"x1/run", "x2/run"} and set(played) == {"seeds-x1-run", "seeds-x2-run"}
    assert set(seeds["learning_curves"]) == {"x1/run", "x2/run"}
    with pytest.raises(ValueError, match="a run is given twice"):
        compare_module.check_runs([tmp_path / "x1" / "run", tmp_path / "x1" / "run"])
