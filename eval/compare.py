"""``handover compare --out DIR``: learned agents against every baseline, on every held-out suite.

Every policy plays every suite through ``eval.harness.evaluate`` (``DIR/<suite>/``, resumable), so
all policies face the same episodes and the comparison is **paired**:

* rates (handover, false release, drop and its causes, missed handover over pull episodes) with
  Wilson 95 % intervals, latency median and p90, the declared objective, peak force (the
  harness's summary), and false releases over the episodes without a pull;
* exact McNemar tests against ``gmm-bayes`` on success (``handover`` or ``held``), false release
  and drop: the two-sided binomial test on the discordant pairs (scipy ``binomtest``, McNemar 1947;
  exact, as the discordant counts here are often below 25);
* false releases broken down by the event type in progress at the release (from the record's
  scenario and release time; "none" when the person was doing nothing);
* the distance to the issue's targets (false release <= 1 %, drop <= 1 %, missed <= 2 % of pulls
  on ``test``, twice those on ``holdout-objects``);
* the trade-off figure (``frontier``: success against median latency on the selection data,
  ``FRONTIER_SUITES``): each learned agent's candidate thresholds from its decision file, each
  rule's and GMM's sweep (``NAME@VALUE``) played, as curves with the declared objective's choice
  starred, each other policy (the oracle first) as a point, on the first ``figure_episodes`` of each;
* with ``--runs``: learning curves of every seed (PNG) and the across-seed interquartile mean of
  each seed's ``best.zip`` on the first ``figure_episodes`` of ``SEED_SUITE`` with
  stratified-bootstrap intervals (``rliable``);
* ``DIR/comparison.md`` (the report) and ``DIR/comparison.json`` (every figure in it).

Every argument is checked before anything is played (suites, caps, runs, and each policy's first
step: ``eval.harness.check_policies``).  Each suite's directory may be grown: a later call with
more policies plays only theirs (``eval.harness``).
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import numpy as np

from baselines import BASELINES
from eval.harness import (ORACLE, EPISODES_FILE, check_policies, evaluate, policy_label, success_count,
                          summarize_by_policy)
from eval.statistics import mcnemar_exact, number_cell, percent_cell, percent_of, rate_with_ci
from handover_gym.scenarios import Scenario
from handover_gym.suites import SUITES, load_suite
from handover_gym.outcome import SUCCESS_STATUSES
from handover_gym.plotting import pyplot
from train.agent_policy import AGENTS, shipped_path

COMPARE_SUITES = ("test", "holdout-objects", "noise-stress", "receivers", "unintended-grasps", "gentle-pulls",
                  "paper")
REFERENCE = "gmm-bayes"
PAIRED_METRICS = {"success": lambda r: r["status"] in SUCCESS_STATUSES,
                  "false_release": lambda r: r["status"] == "false_release",
                  "drop": lambda r: r["status"] == "drop"}
# the sweeps' values bracket each rule's tuned parameter (baselines/rules.py, baselines/gmm_bayes.py)
SWEEPS = {"threshold": (0.4, 0.6, 0.8, 1.0, 1.3), "load-share": (0.3, 0.45, 0.6, 0.75),
          "gmm-bayes": (0.5, 0.8, 0.9, 0.97, 0.995)}
SEED_SUITE = "test"
POINT_MARKERS = "osD^vP*X<>"
# the bounds (%), on test; twice these on holdout-objects (suite: factor on the bounds)
TARGETS_PERCENT = {"false_release_rate": 1.0, "drop_rate": 1.0, "missed_handover_rate": 2.0}
TARGET_SUITES = {"test": 1, "holdout-objects": 2}
ALL_SUITES = "*"  # the key of an episodes cap that applies to every suite not named


def default_policies() -> list[str]:
    """The shipped agents (those whose files exist) and every baseline."""
    return [name for name in AGENTS if shipped_path(name).exists()] + list(BASELINES)


def check_suites(names: tuple[str, ...] | list[str]) -> list[str]:
    """The suites named, repeats removed; ValueError naming the allowed suites for an unknown one
    or for none at all (a typo must not give an empty report and exit 0)."""
    unknown = [n for n in names if n not in SUITES]
    if unknown or not names:
        raise ValueError(f"suites must be among {list(SUITES)}, got {unknown or 'none'}")
    return list(dict.fromkeys(names))


def run_labels(run_dirs: list[Path]) -> dict[str, Path]:
    """``{label: run_dir}``: each run's label is the shortest tail of its path (``run``,
    ``x1/run``, ...) that no other run shares, so that two runs with one basename both get a row;
    ValueError for a run given twice."""
    resolved = [Path(r).resolve() for r in run_dirs]
    if len(set(resolved)) != len(resolved):
        raise ValueError(f"runs: a run is given twice in {[str(r) for r in run_dirs]}")
    labels = {}
    for path in resolved:
        for depth in range(1, len(path.parts) + 1):
            tail = "/".join(path.parts[-depth:])
            if sum("/".join(other.parts[-depth:]) == tail for other in resolved) == 1:
                labels[tail] = path
                break
    return labels


def check_runs(run_dirs: list[Path]) -> dict[str, Path]:
    """``{label: run_dir}`` (``run_labels``) once every run is checked: ValueError naming the run
    or seed (``train.curves.seed_runs``: every seed that holds no evaluations is named) that is
    missing or holds no evaluations, no readable ``train.json`` or no ``best.zip``; checked before
    anything is played (a mistyped or half-written run is an error, not a row of zeros)."""
    from train.curves import run_algo, seed_runs

    labels = run_labels(run_dirs)
    for run_dir in labels.values():
        if not run_dir.is_dir():
            raise ValueError(f"runs: {run_dir} is not a directory")
        for path in seed_runs(run_dir).values():
            missing = [name for name in ("train.json", "best.zip") if not (path / name).exists()]
            if missing:
                raise ValueError(f"runs: {path} holds no {' and no '.join(missing)}")
            run_algo(path)  # readable
    return labels


def read_records(run_dir: Path) -> list[dict]:
    return [json.loads(line) for line in (run_dir / EPISODES_FILE).read_text().splitlines() if line.strip()]


def paired_tests(records: list[dict], name: str, reference: str = REFERENCE) -> dict:
    """Per paired metric (``PAIRED_METRICS``): ``{"policy_only", "reference_only", "p"}`` on the
    episodes both played (``eval.statistics.mcnemar_exact``)."""
    return mcnemar_exact(records, name, reference, PAIRED_METRICS)


def event_at_release(record: dict) -> str:
    """The type of the person's event in progress at the release ("none" if none)."""
    t = record["release_time_s"]
    scenario = Scenario.from_dict(record["scenario"])
    active = [e.type for e in scenario.events if e.start <= t <= e.end]
    return "+".join(sorted(active)) if active else "none"


def false_release_breakdown(records: list[dict], name: str) -> dict[str, int]:
    return dict(Counter(event_at_release(r) for r in records if r["policy"] == name
                        and r["status"] == "false_release").most_common())


def drop_causes(records: list[dict], name: str) -> dict[str, int]:
    """Drops by their recorded cause (``drop_cause``, from v1 on; "unrecorded" before)."""
    return dict(Counter(r.get("drop_cause") or "unrecorded" for r in records
                        if r["policy"] == name and r["status"] == "drop"))


def parse_episodes(text: str | None) -> dict[str, int]:
    """``--episodes``: ``N`` (the first N episodes of every suite) or ``N,SUITE=M,...`` (M for the
    suites named, N for the others); either part may be left out.  ``{}`` (None): whole suites."""
    caps: dict[str, int] = {}
    for part in (text or "").split(","):
        if not part.strip():
            continue
        name, sep, value = part.strip().rpartition("=")
        if sep and name not in SUITES:
            raise ValueError(f"episodes: suite must be one of {list(SUITES)}, got {name!r}")
        try:
            count = int(value)
        except ValueError:
            count = 0
        if count < 1:
            raise ValueError(f"episodes: {part.strip()!r} must give a positive integer count")
        caps[name if sep else ALL_SUITES] = count
    return caps


def _cap_text(caps: dict[str, int]) -> str:
    if not caps:
        return ""
    parts = [f"first {n} episodes of {'each other suite' if name == ALL_SUITES else name}"
             for name, n in sorted(caps.items(), key=lambda kv: kv[0] == ALL_SUITES)]
    return ", " + ", ".join(parts)


def _cap(caps: dict[str, int], name: str) -> int | None:
    """The episodes cap of suite ``name`` (``parse_episodes``'s caps; None: the whole suite)."""
    return caps.get(name, caps.get(ALL_SUITES))


def _suite(name: str, caps: dict[str, int]) -> list[Scenario]:
    scenarios = load_suite(name)
    cap = _cap(caps, name)
    return scenarios if cap is None else scenarios[:cap]


def false_release_without_pull(records: list[dict], name: str) -> dict:
    """``name``'s false releases over the episodes nobody pulls in (``rate_with_ci``): a gentle pull
    must be told apart from a gentle push, and this is where telling them apart fails."""
    mine = [r for r in records if r["policy"] == name and not r["has_pull"]]
    return rate_with_ci(sum(r["status"] == "false_release" for r in mine), len(mine))


def suite_table(suite: str, summary: dict, tests: dict, without_pull: dict) -> list[str]:
    header = ["policy", "success %", "handover %", "false release %", "false release % of no-pull episodes",
              "drop %", "missed % of pulls", "latency median / p90 (s)", "objective", "peak force (N)",
              f"McNemar p vs {REFERENCE}: success / FR / drop"]
    lines = [f"### {suite}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for name, entry in summary.items():
        p = tests.get(name)
        cells = [policy_label(name), percent_of(success_count(entry), entry["episodes"]), percent_cell(entry["handover_rate"]),
                 percent_cell(entry["false_release_rate"]), percent_cell(without_pull[name]), percent_cell(entry["drop_rate"]),
                 percent_cell(entry["missed_handover_rate"]),
                 f"{number_cell(entry['latency_median_s'])} / {number_cell(entry['latency_p90_s'])}",
                 number_cell(entry["objective"], 3), number_cell(entry["peak_force_median_N"]),
                 "—" if p is None else " / ".join(f"{p[m]['p']:.3g}" for m in PAIRED_METRICS)]
        lines.append("| " + " | ".join(cells) + " |")
    return lines + [""]


def distance_to_targets(summaries: dict, policies: list[str]) -> dict:
    """Per policy and target suite: each targeted rate (%), its bound (%), and whether it is met."""
    table = {}
    for suite, factor in TARGET_SUITES.items():
        if suite not in summaries:
            continue
        for name in policies:
            entry = summaries[suite][name]
            table.setdefault(name, {})[suite] = {
                key: {"rate": 100 * (entry[key]["rate"] or 0.0), "bound": factor * bound,
                      "met": 100 * (entry[key]["rate"] or 0.0) <= factor * bound}
                for key, bound in TARGETS_PERCENT.items()}
    return table


def target_table(targets: dict) -> list[str]:
    first = next(iter(targets.values()))  # every policy has the same suites and bounds
    header = ["policy"] + [f"{suite}: {key.removesuffix('_rate').replace('_', ' ')} % (≤ {v['bound']:g})"
                           for suite, rates in first.items() for key, v in rates.items()]
    base, doubled = TARGET_SUITES
    lines = ["## Distance to the targets", "",
             "The issue's bounds: false release ≤ 1 %, drop ≤ 1 %, missed handover ≤ 2 % of pulls on "
             f"{base}, twice those on {doubled}; **bold** where met.", "",
             "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for name, per_suite in targets.items():
        cells = [name] + [(f"**{v['rate']:.1f}**" if v["met"] else f"{v['rate']:.1f}")
                          for rates in per_suite.values() for v in rates.values()]
        lines.append("| " + " | ".join(cells) + " |")
    return lines + [""]


FRONTIER_SUITES = ("validation", "validation-gentle")  # the selection data: what every choice reads


def _frontier_point(figures: dict) -> tuple[float, float] | None:
    """(median latency s, success %) of a rule's figures (``rule_figures``' or the harness's
    summary's), None for a rule without a handover."""
    latency = figures["latency_median_s"]  # both give it by this name; success differs
    success = figures["success_rate"] if "success_rate" in figures else success_count(figures) / figures["episodes"]
    return None if latency is None else (float(latency), 100 * float(success))


def agent_frontier(name: str) -> dict:
    """A shipped agent's frontier from its decision file: every candidate rule's validation figures
    as ``train.decision`` (and the classifier's ``select_rule``) recorded them when it was chosen,
    ``{"curve": [(latency_s, success %, threshold)], "chosen": (latency_s, success %)}``.  The
    classifier's curve holds its chosen confirmation count fixed; a file chosen before the
    declared objective (no latency recorded) is a ValueError naming it."""
    from train.agent_policy import SB3_ALGOS, read_decision

    path = shipped_path(name)
    if name in SB3_ALGOS:
        decision = read_decision(path, name)
        if decision is None:
            raise ValueError(f"{path}: no decision file; the frontier needs one (handover campaign decide)")
        rules = {float(t): f for t, f in decision["candidates"].items()}
        chosen = float(decision["threshold"])
    else:
        meta = json.loads(path.with_suffix(".json").read_text())
        rules = {float(t): f for key, f in meta["validation"].items()
                 for t, c in [key.split("x")] if int(c) == meta["confirm"]}
        chosen = float(meta["threshold"])
    if any("latency_median_s" not in f for f in rules.values()):
        raise ValueError(f"{path}: its decision holds no latency (chosen before the declared objective); "
                         "decide it again (handover campaign decide)")
    curve = sorted((*point, t) for t, f in rules.items() if (point := _frontier_point(f)) is not None)
    return {"curve": curve, "chosen": _frontier_point(rules[chosen])}


def plot_frontier(frontiers: dict[str, dict], points: dict[str, tuple[float, float]], out_png: Path) -> None:
    """Success against median latency: each policy's rules as a curve, the one the declared
    objective chose as a star on it, each policy without a swept parameter as a point."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9.0, 4.8))
    for k, (name, frontier) in enumerate(frontiers.items()):
        xs, ys, _ = zip(*sorted(frontier["curve"], key=lambda point: point[2]))  # as the threshold rises
        ax.plot(xs, ys, color=f"C{k}", linewidth=1, marker="." if len(xs) < 20 else None, label=name)
        if frontier["chosen"] is not None:
            ax.plot(*frontier["chosen"], marker="*", markersize=12, color=f"C{k}", markeredgecolor="k",
                    linestyle="none")
    for j, (name, point) in enumerate(points.items()):
        ax.plot(*point, marker=POINT_MARKERS[j % len(POINT_MARKERS)], markersize=8, linestyle="none",
                color="k" if name == ORACLE else f"C{len(frontiers) + j}", label=name)
    ax.plot([], [], marker="*", markersize=12, color="w", markeredgecolor="k", linestyle="none",
            label="the objective's choice")
    ax.set_xlabel("median handover latency (s)")
    ax.set_ylabel("success (%)")
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))  # beside the curves, not over them
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out_png, dpi=120)
    plt.close(fig)


def frontier(out: Path, policies: list[str], episodes: int | None, workers: int, play: str = "replay") -> dict:
    """Each policy's frontier on the first ``episodes`` of each ``FRONTIER_SUITES`` (all: None):
    the shipped agents' from their decision files (``agent_frontier``: those were chosen on the
    whole selection data), the swept baselines' (``SWEEPS``) played by the harness on those
    episodes with their tuned defaults as the chosen points, and every other policy (the oracle
    first, which needs ``play="replay"``) as a point; ``out/frontier.png``; returns the plotted figures."""
    scenarios = [s for suite in FRONTIER_SUITES for s in load_suite(suite)[:episodes]]
    swept = [base for base in SWEEPS if base in BASELINES and base in policies]
    agents = [name for name in policies if name in AGENTS]
    others = [name for name in dict.fromkeys([ORACLE, *policies]) if name not in swept and name not in agents]
    if play != "replay" and ORACLE in others:
        others.remove(ORACLE)
    sweep_names = [f"{base}@{v}" for base in swept for v in SWEEPS[base]]
    summary = evaluate(scenarios, sweep_names + swept + others, out / "sweep-validation", workers=workers, play=play)
    frontiers = {name: agent_frontier(name) for name in agents}
    for base in swept:
        curve = [(*point, v) for v in SWEEPS[base] if (point := _frontier_point(summary[f"{base}@{v}"])) is not None]
        frontiers[base] = {"curve": sorted(curve), "chosen": _frontier_point(summary[base])}
    points = {name: point for name in others if (point := _frontier_point(summary[name])) is not None}
    plot_frontier(frontiers, points, out / "frontier.png")
    return {"episodes": len(scenarios), "suites": list(FRONTIER_SUITES), "frontiers": frontiers, "points": points}


def seed_policies(run_dir: Path) -> dict[str, str]:
    """``{seed: "ALGO:PATH/best.zip"}``: the policy of each seed of a run (``train.curves.seed_runs``)."""
    from train.curves import run_algo, seed_runs

    return {seed: f"{run_algo(path)}:{path / 'best.zip'}" for seed, path in seed_runs(run_dir).items()}


def _seed_directory(label: str) -> str:
    """The comparison's directory of one run's seeds (a label's ``/`` made ``-``)."""
    return "seeds-" + label.replace("/", "-")


def seed_figures(out: Path, labels: dict[str, Path], episodes: int | None, workers: int) -> dict:
    """Learning curves of every run (``{label: run_dir}``, ``check_runs``), and each seed's
    ``best.zip`` on the first ``episodes`` of ``SEED_SUITE`` (all: None) with rliable's IQM."""
    from train.curves import iqm_intervals, plot_learning_curves

    curves = plot_learning_curves(labels, out / "learning_curves.png")
    scores, per_seed = {}, {}
    for label, run_dir in labels.items():
        names = seed_policies(run_dir)
        summary = evaluate(load_suite(SEED_SUITE)[:episodes], list(names.values()), out / _seed_directory(label),
                           workers=workers)
        success = [success_count(summary[n]) / summary[n]["episodes"] for n in names.values()]
        per_seed[label] = dict(zip(names, success))
        scores[label] = np.asarray(success)[:, None]
    return {"learning_curves": curves, "per_seed_success": per_seed, "iqm": iqm_intervals(scores)}


def compare(out: Path | str, policies: list[str] | None = None, suites: tuple[str, ...] = COMPARE_SUITES,
            episodes: int | str | None = None, workers: int = 2, sweep: bool = True,
            runs: list[Path] | None = None, figure_episodes: int | None = None, play: str = "replay") -> dict:
    """Write ``comparison.md`` / ``.json`` (and the figures) in ``out``; returns the JSON.
    ``episodes`` caps each suite (an int: every suite; a string: ``parse_episodes``);
    ``figure_episodes`` caps the trade-off's episodes of each selection suite and the seeds'
    evaluations on ``test`` (None: as many as ``test`` plays).  Every argument is checked first (ValueError naming it): suites
    (``check_suites``), caps, ``runs`` (``check_runs``) and every policy, the seeds' too
    (``eval.harness.check_policies``).  ``play``: ``"replay"`` records each episode once and plays
    only the releases (``eval.harness.ReplayRunner``; needed for ``oracle``), ``"full"`` every episode anew."""
    out = Path(out)
    if figure_episodes is not None and (isinstance(figure_episodes, bool) or not isinstance(figure_episodes, int)
                                        or figure_episodes < 1):
        raise ValueError(f"figure_episodes must be an integer >= 1 (or None: as test), got {figure_episodes!r}")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    episodes = parse_episodes(None if episodes is None else str(episodes))
    present = check_suites(suites)
    labels = check_runs([Path(r) for r in runs]) if runs else {}
    test_cap = _cap(episodes, SEED_SUITE)
    figure_episodes = test_cap if figure_episodes is None else min(figure_episodes, test_cap or figure_episodes)
    policies = list(dict.fromkeys(policies or default_policies()))
    if REFERENCE not in policies:
        policies.append(REFERENCE)
    seed_names = [name for run_dir in labels.values() for name in seed_policies(run_dir).values()]
    check_policies([n for n in policies if n != ORACLE] + seed_names, load_suite(SEED_SUITE)[0])  # every policy, before any is played
    result = {"policies": policies, "suites": present, "episodes_cap": episodes,
              "summaries": {}, "mcnemar": {}, "false_release_by_event": {}, "drop_causes": {},
              "false_release_without_pull": {}}
    lines = ["# Comparison of release policies", "",
             f"Every policy on the same episodes of each suite (harness seed 0{_cap_text(episodes)}). "
             "Rates in % with Wilson 95 % intervals; *success* is a handover or, without a pull, holding; "
             f"McNemar: exact two-sided test on the discordant episodes against {REFERENCE}.", ""]
    for suite in present:
        summary = evaluate(_suite(suite, episodes), policies, out / suite, workers=workers, play=play)
        records = read_records(out / suite)
        tests = {name: paired_tests(records, name) for name in policies if name != REFERENCE}
        result["summaries"][suite], result["mcnemar"][suite] = summary, tests
        result["false_release_by_event"][suite] = {n: false_release_breakdown(records, n) for n in policies}
        result["drop_causes"][suite] = {n: drop_causes(records, n) for n in policies}
        result["false_release_without_pull"][suite] = without_pull = {
            n: false_release_without_pull(records, n) for n in policies}
        lines += suite_table(suite, summary, tests, without_pull)
        lines += ["False releases by the event in progress at the release: " + "; ".join(
            f"{n}: {b or '—'}" for n, b in result["false_release_by_event"][suite].items()), "",
                  "Drops by cause: " + "; ".join(f"{n}: {c or '—'}" for n, c in result["drop_causes"][suite].items()), ""]
    if next(iter(TARGET_SUITES)) in present:
        result["targets"] = targets = distance_to_targets(result["summaries"], policies)
        lines += target_table(targets)
    if sweep:
        result["frontier"] = drawn = frontier(out, policies, figure_episodes, workers, play)
        lines += ["## The trade-off: success against latency", "",
                  f"Each policy's success against its handovers' median latency as its threshold sweeps, on "
                  f"{drawn['episodes']} episodes of {' and '.join(FRONTIER_SUITES)} (the selection data): the "
                  "learned agents' every candidate threshold as recorded in their decision files, the rules' "
                  "sweeps played; a star marks the declared objective's choice (handover_gym.objective), "
                  "each other policy is a point.", "", "![success against median latency](frontier.png)", "",
                  "| policy | chosen: median latency | chosen: success | fastest rule within 2 points of the best success |",
                  "| --- | --- | --- | --- |"]
        for name, f in drawn["frontiers"].items():
            best = max(y for _, y, _ in f["curve"])
            fastest = min((x, y, t) for x, y, t in f["curve"] if y >= best - 2.0)
            chosen = "| - | - |" if f["chosen"] is None else f"| {f['chosen'][0]:.2f} s | {f['chosen'][1]:.1f} % |"
            lines.append(f"| {name} {chosen} {fastest[2]:.4g}: {fastest[0]:.2f} s, {fastest[1]:.1f} % |")
        lines += [f"| {name} (point) | {x:.2f} s | {y:.1f} % | - |" for name, (x, y) in drawn["points"].items()] + [""]
    if labels:
        result["seeds"] = seeds = seed_figures(out, labels, figure_episodes, workers)
        lines += ["## Training seeds", "", "![validation success against env steps](learning_curves.png)", "",
                  f"Success on the first {figure_episodes or len(load_suite(SEED_SUITE))} {SEED_SUITE} episodes of each seed's best.zip; interquartile mean across seeds with "
                  "stratified-bootstrap 95 % intervals (rliable).", "",
                  "| run | seeds | per-seed success | IQM [95 % CI] |", "|---|---|---|---|"]
        for label, iqm in seeds["iqm"].items():
            per = ", ".join(f"{s}: {v:.3f}" for s, v in seeds["per_seed_success"][label].items())
            lines.append(f"| {label} | {iqm['runs']} | {per} | {iqm['iqm']:.3f} [{iqm['ci95'][0]:.3f}, {iqm['ci95'][1]:.3f}] |")
        lines.append("")
    out.mkdir(parents=True, exist_ok=True)
    (out / "comparison.json").write_text(json.dumps(result, indent=1) + "\n")
    (out / "comparison.md").write_text("\n".join(lines))
    return result
