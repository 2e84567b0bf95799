"""Policies scored on a labelled recording of a suite: no physics at all.

A recording made with labels (``handover record --suite S``, ``--no-snapshots`` allowed) holds
each episode's never-release observations and what a release at every step earns (the exact
label, ``replay.label``: played branches; checked against full plays by
``eval.bench.replay_check``, measured: docs/harness.md, "Labels against full plays").  A policy's episode is its release step on the recorded observations
(``eval.harness.release_step``, the harness's own loop) and that step's label -- or the
recorded end if it never releases.  So a suite of 1000 episodes costs each policy only its
forward passes; the recording is paid once for every policy there will ever be.

What it gives: status, release step and latency per episode, hence every rate of the harness's
summary (with the same Wilson intervals), the median latency, and McNemar's exact test against
GMM-Bayes on success, false release and drop (``eval.compare.paired_tests``).  What it does not:
the branch's peak force, drop cause or the person's load share (those need the branch played:
``handover eval``, which plays only the release from the recording's snapshots).

    handover labelled --recording recordings/test.h5 --policy gmm-bayes,oracle,dqn:RUN/best.zip --out DIR
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from eval.compare import paired_tests
from eval.harness import ORACLE, observation_kwargs, release_step
from eval.policies import make_policy
from eval.statistics import median, number_cell, percent_cell, rate_with_ci
from handover_gym import replay
from handover_gym.replay import recording_file
from handover_gym.observations import DEFAULT_WINDOW, ObservationBuilder
from handover_gym.run_files import file_sha256
from handover_gym.scenarios import Scenario
from handover_gym.outcome import SUCCESS_STATUSES
from train.episodes import labelled_status

STATUSES = ("handover", "false_release", "drop", "missed_handover", "over_force", "held", "truncated")
REFERENCE = "gmm-bayes"


def labelled_records(episodes: list[replay.RecordedEpisode], name: str, env_kwargs: dict | None = None) -> list[dict]:
    """One record per episode of policy ``name`` (``oracle``: the first handover label)."""
    policy = None if name == ORACLE else make_policy(name)
    seen = observation_kwargs(policy, env_kwargs or {})  # a learned agent's own, as trained
    mode, window = seen["observation"], seen["window"]
    records = []
    for episode in episodes:
        if episode.labels is None:
            raise ValueError(f"episode {episode.index} has no labels (record without --no-labels)")
        if policy is None:
            k = episode.oracle_step()
        else:
            k = release_step(policy, episode.observations(mode, window))
        status = labelled_status(episode, k)
        latency = None if k is None or np.isnan(episode.labels.latency_s[k]) else float(episode.labels.latency_s[k])
        records.append({"index": episode.index, "policy": name, "status": status, "release_step": k,
                        "latency_s": latency, "has_pull": Scenario.from_dict(episode.scenario).pull is not None})
    return records


def summary_of(records: list[dict]) -> dict:
    """Rates (Wilson 95 %; missed handovers over the episodes with a pull), success, median latency."""
    n, pulls = len(records), sum(r["has_pull"] for r in records)
    entry = {"episodes": n, "episodes_with_pull": pulls}
    for status in STATUSES:
        total = pulls if status == "missed_handover" else n
        entry[f"{status}_rate"] = rate_with_ci(sum(r["status"] == status for r in records), total)
    entry["success_rate"] = rate_with_ci(sum(r["status"] in SUCCESS_STATUSES for r in records), n)
    latencies = [r["latency_s"] for r in records if r["status"] == "handover"]
    entry["latency_median_s"] = median(latencies)
    return entry


def evaluate_labelled(recording: Path | str, policy_names: list[str], out: Path | str, observation: str = "features",
                      window: int = DEFAULT_WINDOW) -> dict:
    """Every policy on the recording, seeing the ``observation`` mode with ``window`` (a recording
    serves every mode); ``OUT/labelled.json`` (records, summaries, McNemar against GMM-Bayes when
    it is among the policies, the recording's path and sha256) and ``OUT/labelled.md``."""
    if not policy_names:
        raise ValueError("policy: names no policy (comma-separated names, e.g. gmm-bayes,oracle)")
    ObservationBuilder(observation, window)  # a bad mode or window is a ValueError naming it, before any work
    dataset = recording_file.load(recording)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    records, summaries, costs = [], {}, {}
    for name in policy_names:
        started = time.process_time()
        mine = labelled_records(dataset.episodes, name, {"observation": observation, "window": window})
        costs[name] = time.process_time() - started
        records += mine
        summaries[name] = summary_of(mine)
    tests = {name: paired_tests(records, name, REFERENCE) for name in policy_names
             if REFERENCE in policy_names and name != REFERENCE}
    result = {"recording": str(recording), "recording_sha256": file_sha256(recording),
              "observation": observation, "window": window, "episodes": len(dataset.episodes), "summaries": summaries,
              "mcnemar_vs_gmm_bayes": tests, "cpu_s_per_policy": costs, "records": records}
    (out / "labelled.json").write_text(json.dumps(result, indent=1) + "\n")
    (out / "labelled.md").write_text(markdown(result) + "\n")
    return result


def _cell(rate: dict) -> str:
    return percent_cell(rate, interval=False, missing="—")


def markdown(result: dict) -> str:
    lines = [f"{result['episodes']} episodes of {result['recording']}, outcomes from the exact labels",
             "", "| policy | success % | handover % | false release % | drop % | missed % (of pulls) | held % | "
             "median latency s | McNemar p on success vs gmm-bayes |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for name, s in result["summaries"].items():
        test = result["mcnemar_vs_gmm_bayes"].get(name)
        p = "—" if test is None else f"{test['success']['p']:.2g} ({test['success']['policy_only']} vs " \
                                     f"{test['success']['reference_only']})"
        latency = number_cell(s["latency_median_s"], 2, missing="—")
        lines.append(f"| {name} | {_cell(s['success_rate'])} | {_cell(s['handover_rate'])} | "
                     f"{_cell(s['false_release_rate'])} | {_cell(s['drop_rate'])} | {_cell(s['missed_handover_rate'])} | "
                     f"{_cell(s['held_rate'])} | {latency} | {p} |")
    return "\n".join(lines)


def build_parser(prog: str | None = None) -> argparse.ArgumentParser:
    """``handover labelled``'s command line."""
    parser = argparse.ArgumentParser(prog=prog, description="policies scored on a labelled recording of a suite")
    parser.add_argument("--recording", type=Path, required=True, help="a labelled recording (handover record --suite S)")
    parser.add_argument("--policy", required=True, help="comma-separated policy names (as handover eval's, and oracle)")
    parser.add_argument("--observation", default="features", help="the observation mode the policies see (default features)")
    parser.add_argument("--window", type=int, default=DEFAULT_WINDOW, help=f"its window (default {DEFAULT_WINDOW})")
    parser.add_argument("--out", type=Path, required=True)
    return parser


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    args = build_parser(prog).parse_args(argv)
    try:
        result = evaluate_labelled(args.recording, [p.strip() for p in args.policy.split(",") if p.strip()], args.out,
                                   args.observation, args.window)
    except (ValueError, OSError) as err:
        print(f"eval.labelled: {err}", file=sys.stderr)
        return 2
    print(markdown(result))
    return 0


if __name__ == "__main__":  # the command of the previous layout, for one release
    from handover_gym.moved_modules import warn_old_command

    warn_old_command("handover labelled")
    raise SystemExit(main())
