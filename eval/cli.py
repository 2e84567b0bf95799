"""The ``handover`` command: one entry point, one subcommand per job.

    handover figure position-vs-effort --out DIR   Fig. 1 (PNG + position_vs_effort.json)
    handover bench --out DIR [--quick]             the costs: inner loop, env, GMM, vector envs, harness, training
    handover holding --out DIR                     the holding table of Sec. III-A (holding.json)
    handover sensor-report --out DIR               BioTac estimate against the true contact forces
    handover eval --suite NAME --policy A,B --out DIR   policies over a suite (summary.json, .md)
    handover collect / fit-gmm / tune              the GMM-Bayes model and the baselines' thresholds
    handover make-suites --out DIR                 the fixed scenario suites (handover_gym/data/suites/*.json)
    handover ship-grasps                           the settled grasps shipped in handover_gym/data
    handover video --scenario FILE.json --out clip.mp4   a clip of one episode
    handover soak --out DIR                        reliability: memory over 10^5 steps, kill-and-resume
    handover paper --out DIR                       the main job: the paper experiment and its report
    handover train --algo ppo --seed 0 --out DIR   train a learned agent (train/training_run.py; classifier too)
    handover compare --out DIR                     agents against every baseline on the held-out suites
    handover record --suite NAME --out FILE.h5     never-release recordings with snapshots and exact labels
    handover replay-check --out DIR [--dense]      the labels against full plays (sampled pairs, or every pull step)
    handover export-minari --recording FILE.h5 --dataset-id ID   a recording as a Minari dataset
    handover campaign train --algos ppo,dqn --seeds 0,1 --steps N --out DIR   the training budget (train/driver.py;
                                                   then campaign decide, export, report; campaign ablation)
    handover decide --algo dqn --agent RUN/best.zip   a trained agent's release threshold, chosen on validation
    handover classifier --out DIR --dataset FILE.h5   the supervised reference with every option (train --algo classifier: its defaults)
    handover sweep --algo ppo --space FILE.yml --steps N --out DIR   a Ray Tune hyperparameter sweep
    handover labelled --recording FILE.h5 --policy A,B --out DIR   policies scored on a labelled recording
    handover outcome-table SUITE=DIR ...           outcomes per suite and policy, drops by cause
    handover replay-figure --out FILE.png          the stopping structure of one episode
    handover bench-replay FILE.h5                  the replay env's steps per second
    handover bench-reset                           first resets against warm ones
    handover bench-clients --out DIR               the env's rate through rl-zoo3, CleanRL and SB3

Parsing is argparse's; each subcommand's work lives in its own module.  The subcommands of
``DELEGATED`` keep their parser in their module (``build_parser(prog)``) and run its ``main(argv,
prog)``: ``python -m MODULE``, their command before, is its deprecated alias for one release.  ``--version N`` (figure,
bench, holding, sensor-report, paper) picks the world's version, default the env's latest.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from pathlib import Path

FIGURES = ("position-vs-effort", "rotation-forces", "rotation-then-pull")
# subcommand -> (the module whose build_parser(prog) and main(argv, prog) it runs, its help)
DELEGATED = {
    "campaign": ("train.driver", "the training budget in one resumable command: train, decide, export, report, ablation"),
    "decide": ("train.decision", "choose a trained agent's release threshold on validation (its decision file)"),
    "classifier": ("train.classifier", "train the supervised reference classifier, with every option "
                   "(recorded training sets, reselection; handover train --algo classifier is its defaults)"),
    "sweep": ("train.sweep", "a hyperparameter sweep with Ray Tune, selected on validation"),
    "labelled": ("eval.labelled", "policies scored on a labelled recording of a suite (no physics)"),
    "outcome-table": ("eval.outcome_table", "every policy's outcomes on several suites, drops by cause"),
    "replay-figure": ("eval.paper.replay_figure", "the stopping structure of one episode, as a figure"),
    "bench-replay": ("eval.bench.replay", "the replay env's steps per second over a recording"),
    "bench-reset": ("eval.bench.reset", "a new env's first resets against the same resets warm"),
    "bench-clients": ("eval.bench.clients", "the env's rate through rl-zoo3, CleanRL and SB3 beside the batched env"),
}
# every module with a command line (a ``__main__`` block) -> the handover subcommand that runs it
ENTRY_POINTS = {"eval.cli": None, "train.training_run": "train",
                **{module: command for command, (module, _) in DELEGATED.items()}}
USAGE_ERROR_EXIT = 2  # argparse's exit code for a bad command line


def _figure(args: argparse.Namespace) -> dict:
    from eval.paper.fig1 import write_fig1
    from eval.paper.figures import write_rotation_forces, write_rotation_then_pull

    writers = {"position-vs-effort": write_fig1, "rotation-forces": write_rotation_forces,
               "rotation-then-pull": write_rotation_then_pull}
    return writers[args.name](args.out, version=args.version)


def _eval(args: argparse.Namespace) -> dict:
    from eval.harness import evaluate
    from handover_gym.suites import load_suite

    names = [n.strip() for n in args.policy.split(",") if n.strip()]
    workers = args.workers if args.workers is not None else (None if args.backend == "ray" else 2)
    return evaluate(load_suite(args.suite), names, args.out, workers=workers, seed=args.seed,
                    backend=args.backend, address=args.address, play="full" if args.full_play else "replay")


def _collect(args: argparse.Namespace) -> dict:
    from baselines.training import collect

    return collect(args.episodes, args.out, seed=args.seed)


def _fit_gmm(args: argparse.Namespace) -> dict:
    from baselines.training import fit

    return fit(args.data, args.out)


def _tune(args: argparse.Namespace) -> dict:
    from eval.tuning import tune

    return tune(args.out, workers=args.workers)


def _bench(args: argparse.Namespace) -> tuple[str, int]:
    """One line per section (its status and wall time) and the file's path; exit code 1 when a
    section failed (its error is in bench.json, the other sections' figures too)."""
    from eval.bench.sections import write_bench

    result = write_bench(args.out, quick=args.quick, version=args.version)
    lines = [f"handover bench on world v{result['version']}{' (quick)' if result['quick'] else ''}: "
             f"{result['wall_s']:.0f} s"]
    for name, section in result["sections"].items():
        detail = f"{section['wall_s']:.1f} s" if section["status"] == "ok" else section["error"]
        lines.append(f"  {name}: {section['status']} ({detail})")
    failed = [name for name, section in result["sections"].items() if section["status"] != "ok"]
    return "\n".join(lines + [f"Figures: {Path(args.out) / 'bench.json'}"]), 1 if failed else 0


def _holding(args: argparse.Namespace) -> dict:
    from eval.paper.holding import write_holding

    return write_holding(args.out, version=args.version)


def _sensor_report(args: argparse.Namespace) -> dict:
    from eval.paper.sensor_report import write_sensor_report

    return write_sensor_report(args.out, version=args.version)


def _make_suites(args: argparse.Namespace) -> dict:
    from handover_gym.suites import write_suites

    return write_suites(args.out)


def _ship_grasps(args: argparse.Namespace) -> dict:
    from handover_gym.shipped_grasps import ship_grasps

    return ship_grasps(args.out)


def _video(args: argparse.Namespace) -> dict:
    from eval.paper.video import write_video

    return write_video(args.scenario, args.out, release_at_s=args.release_at)


def _soak(args: argparse.Namespace) -> dict:
    if args.train:
        from eval.bench.soak_train import write_train_soak

        return write_train_soak(args.out, kills=args.kills, seed=args.seed)
    from eval.bench.soak import write_soak

    return write_soak(args.out, steps=args.steps, kills=args.kills, seed=args.seed)


def _paper(args: argparse.Namespace) -> str:
    """The paper's release table (Sec. III-B: handovers and false releases of each policy on the
    ``paper`` suite) and the report's path; every other figure is in the report."""
    from eval.paper.report import write_paper_report

    figures = write_paper_report(args.out, version=args.version)
    lines = [f"The paper experiment (Sec. III-B, the paper suite, world v{figures['version']}; the paper: "
             "GMM-Bayes 20 handovers of 20, no false release)", "", "| policy | handovers | false releases | episodes |", "| --- | --- | --- | --- |"]
    lines += [f"| {name} | {st['handovers']} | {st['false_releases']} | {st['episodes']} |"
              for name, st in figures["paper_suite"].items()]
    return "\n".join(lines + ["", f"Report: {figures['report']}"])


def _train(args: argparse.Namespace) -> dict:
    from train.config import check_options

    check_options(args)
    if args.algo == "classifier":
        from train.classifier import train_classifier

        return train_classifier(args.out, seed=args.seed)
    from train.training_run import run

    return run(args)


def _compare(args: argparse.Namespace) -> dict:
    from eval.compare import COMPARE_SUITES, compare

    policies = [n.strip() for n in args.policy.split(",") if n.strip()] if args.policy is not None else None
    if policies == []:
        raise ValueError(f"--policy names no policy, got {args.policy!r} (leave it out for the default set)")
    suites = tuple(s.strip() for s in args.suites.split(",")) if args.suites else COMPARE_SUITES
    runs = [Path(r) for r in args.runs.split(",")] if args.runs else None
    result = compare(args.out, policies, suites, args.episodes, args.workers, not args.no_sweep, runs,
                     args.figure_episodes, play="full" if args.full_play else "replay")
    return {"report": str(Path(args.out) / "comparison.md"), "suites": result["suites"]}


def _add_version(parser: argparse.ArgumentParser) -> None:
    from handover_gym.versions import LATEST_VERSION, VERSIONS

    parser.add_argument("--version", type=int, default=LATEST_VERSION,
                        help=f"the world's version ({', '.join(map(str, VERSIONS))}; default {LATEST_VERSION}, the env's latest)")


def _record(args: argparse.Namespace) -> dict:
    from eval.recording import record_command

    return record_command(args.out, suite=args.suite, episodes=args.episodes, seed=args.seed, stride=args.stride,
                          first=args.first, labels=not args.no_labels, workers=args.workers,
                          snapshots=not args.no_snapshots, progress=True, overwrite=args.overwrite,
                          backend=args.backend, address=args.address)


def _export_minari(args: argparse.Namespace) -> dict:
    from handover_gym.replay.minari_export import export_minari

    return export_minari(args.recording, args.dataset_id, args.observation, args.window)


def _replay_check(args: argparse.Namespace) -> dict:
    from eval.bench.replay_check import check_labels

    return check_labels(args.out, tuple(s.strip() for s in args.suites.split(",") if s.strip()), args.episodes,
                        args.steps_per_episode, args.seed, dense=args.dense)


def delegated_parser(command: str) -> argparse.ArgumentParser:
    """The parser of a subcommand of ``DELEGATED``: its module's, named ``handover COMMAND``."""
    return importlib.import_module(DELEGATED[command][0]).build_parser(prog=f"handover {command}")


def _delegate(command: str, argv: list[str]) -> int:
    result = importlib.import_module(DELEGATED[command][0]).main(argv, prog=f"handover {command}")
    return result if isinstance(result, int) else 0


def build_parser() -> argparse.ArgumentParser:
    """The ``handover`` parser; a subcommand of ``DELEGATED`` takes no arguments here, its module's
    parser reads them (``main`` passes it the rest of the command line)."""
    from baselines import BASELINES
    from handover_gym.suites import SUITES

    parser = argparse.ArgumentParser(prog="handover", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    fig = sub.add_parser("figure", help="reproduce one of the paper's figures")
    fig.add_argument("name", choices=FIGURES)
    fig.add_argument("--out", type=Path, required=True, help="output directory")
    _add_version(fig)
    fig.set_defaults(run=_figure)
    bench = sub.add_parser("bench", help="measure the inner loop, the env, the vector envs, the harness and training")
    bench.add_argument("--out", type=Path, required=True, help="output directory (bench.json, written section by section)")
    bench.add_argument("--quick", action="store_true", help="a few short rounds of every section (a check, not figures)")
    _add_version(bench)
    bench.set_defaults(run=_bench)
    holding = sub.add_parser("holding", help="the holding table (Sec. III-A): every paper object through every non-pull event")
    holding.add_argument("--out", type=Path, required=True, help="output directory (holding.json)")
    _add_version(holding)
    holding.set_defaults(run=_holding)
    sensor = sub.add_parser("sensor-report", help="BioTac estimate (Eq. 1-2) against the true contact forces")
    sensor.add_argument("--out", type=Path, required=True, help="output directory")
    _add_version(sensor)
    sensor.set_defaults(run=_sensor_report)
    ev = sub.add_parser("eval", help="run release policies over a scenario suite")
    ev.add_argument("--suite", required=True, help=f"a suite name ({', '.join(SUITES)}) or a JSON file of scenarios")
    ev.add_argument("--policy", required=True, help=f"comma-separated policy names ({', '.join(BASELINES)}; "
                    "NAME@VALUE sets the parameter; agents ppo, dqn, qr-dqn, recurrent-ppo, classifier "
                    "(train/agents/); AGENT:PATH loads a run's file)")
    ev.add_argument("--out", type=Path, required=True, help="output directory (resumable)")
    ev.add_argument("--workers", type=int, default=None,
                    help="worker processes (default 2; at most the cores available), each with its env and policies: "
                    "measured peak RSS 445 MiB per worker with baselines only, 530 MiB with learned agents "
                    "(torch; PSS 270 / 350 MiB), and this process as much again; or Ray actors (default: "
                    "one per CPU of the cluster)")
    ev.add_argument("--backend", choices=("local", "ray"), default="local",
                    help="local processes (default) or a Ray cluster (needs the 'distributed' extra)")
    ev.add_argument("--address", default=None,
                    help="with --backend ray: a running cluster's address (default: a local Ray instance)")
    ev.add_argument("--seed", type=int, default=0, help="episode i uses seed + i (default 0)")
    ev.add_argument("--full-play", action="store_true",
                    help="play every policy's whole episode anew (default: record each episode once, play only "
                    "each policy's release; the records are the same)")
    ev.set_defaults(run=_eval)
    rec = sub.add_parser("record", help="record never-release episodes with snapshots and exact release labels")
    source = rec.add_mutually_exclusive_group(required=True)
    source.add_argument("--suite", help=f"a suite name ({', '.join(SUITES)}) or a JSON file of scenarios "
                        "(episode i with seed i, as the harness plays it)")
    source.add_argument("--episodes", type=int, help="N episodes drawn by the env (training distribution), "
                        "seeds --seed .. --seed + N - 1")
    rec.add_argument("--seed", type=int, default=None, help="with --episodes: the first seed (default 0)")
    rec.add_argument("--first", type=int, default=None, help="with --suite: only its first N episodes")
    rec.add_argument("--stride", type=int, default=20, help="steps between snapshots (default 20)")
    rec.add_argument("--no-labels", action="store_true", help="skip the release labels (replay.label)")
    rec.add_argument("--no-snapshots", action="store_true", help="drop the snapshots once labelled (a training "
                     "set: observations and labels, about a third of the size; no release can be replayed)")
    rec.add_argument("--workers", type=int, default=None, help="recording processes (default 1; capped at the cores), "
                     "or with --backend ray the actors (default: one per CPU of the cluster)")
    rec.add_argument("--backend", choices=("local", "ray"), default="local",
                     help="local processes (default) or a Ray cluster (needs the 'distributed' extra)")
    rec.add_argument("--address", default=None, help="with --backend ray: a running cluster's address (default: a "
                     "local Ray instance)")
    rec.add_argument("--overwrite", action="store_true", help="replace an existing recording (kept whole until the "
                     "new one is written), or start a partial one anew")
    rec.add_argument("--out", type=Path, required=True, help="the recording file (.h5; HDF5, data only; a killed "
                     "record resumes from OUT.parts/ when run again)")
    rec.set_defaults(run=_record)
    mnr = sub.add_parser("export-minari", help="a labelled recording as a Minari dataset (offline RL)")
    mnr.add_argument("--recording", type=Path, required=True, help="a labelled recording (handover record)")
    mnr.add_argument("--dataset-id", required=True, help="the Minari dataset id, e.g. handover/validation-v0")
    mnr.add_argument("--observation", default="features", help="the observation mode stored (default features)")
    mnr.add_argument("--window", type=int, default=5, help="its window (default 5)")
    mnr.set_defaults(run=_export_minari)
    chk = sub.add_parser("replay-check", help="release labels against full plays on sampled (episode, step) pairs, "
                         "or on every step of each episode's pull (--dense)")
    chk.add_argument("--out", type=Path, required=True,
                     help="output directory (pairs.jsonl or dense.jsonl, replay_check.json)")
    chk.add_argument("--dense", action="store_true", help="play every release step of each drawn episode's pull "
                     "(from the step before its onset to the end) against its label; misses per suite and episode")
    chk.add_argument("--suites", default="validation,test")
    chk.add_argument("--episodes", type=int, default=100, help="episodes drawn per suite (default 100)")
    chk.add_argument("--steps-per-episode", type=int, default=10,
                     help="release steps drawn per episode (default 10; not used with --dense)")
    chk.add_argument("--seed", type=int, default=0)
    chk.set_defaults(run=_replay_check)
    col = sub.add_parser("collect", help="labelled GMM training data from never-release rollouts")
    col.add_argument("--episodes", type=int, required=True)
    col.add_argument("--out", type=Path, required=True, help="the .npz file")
    col.add_argument("--seed", type=int, default=100_000, help="first episode seed (default 100000)")
    col.set_defaults(run=_collect)
    fit = sub.add_parser("fit-gmm", help="fit the GMM-Bayes model (Δf_th, mixtures by BIC)")
    fit.add_argument("--data", type=Path, required=True)
    fit.add_argument("--out", type=Path, required=True, help="the model .npz")
    fit.set_defaults(run=_fit_gmm)
    tune = sub.add_parser("tune", help="choose the baselines' thresholds on the validation suite")
    tune.add_argument("--out", type=Path, required=True, help="the harness's output directory")
    tune.add_argument("--workers", type=int, default=2, help="worker processes (default 2; at most the cores available)")
    tune.set_defaults(run=_tune)
    suites = sub.add_parser("make-suites", help="write the fixed scenario suites from their seeds")
    suites.add_argument("--out", type=Path, default=Path("handover_gym/data/suites"), help="output directory (default: handover_gym/data/suites)")
    suites.set_defaults(run=_make_suites)
    grasps = sub.add_parser("ship-grasps", help="settle the grasps that ship with the package (handover_gym/data)")
    grasps.add_argument("--out", type=Path, default=None,
                        help="output file (default: the package's handover_gym/data/settled_grasps.npz)")
    grasps.set_defaults(run=_ship_grasps)
    video = sub.add_parser("video", help="record one episode of a scenario as a video")
    video.add_argument("--scenario", type=Path, required=True, help="a JSON file holding one scenario")
    video.add_argument("--out", type=Path, required=True, help="the video file (.mp4)")
    video.add_argument("--release-at", type=float, default=None,
                       help="release at this time (s); default: never release")
    video.set_defaults(run=_video)
    soak = sub.add_parser("soak", help="reliability figures: memory over a long run, a suite killed and resumed")
    soak.add_argument("--out", type=Path, required=True, help="output directory (soak.json)")
    soak.add_argument("--steps", type=int, default=100_000, help="env steps of the memory soak (default 100000)")
    soak.add_argument("--kills", type=int, default=10, help="times the suite is killed and resumed (default 10)")
    soak.add_argument("--seed", type=int, default=0, help="draws of scenarios, objects and kill points (default 0)")
    soak.add_argument("--train", action="store_true",
                      help="instead: a tiny training run killed --kills times and resumed (eval/bench/soak_train.py)")
    soak.set_defaults(run=_soak)
    from train.training_run import add_arguments

    train = sub.add_parser("train", help="train a learned agent (ppo, dqn, recurrent-ppo) or the classifier")
    add_arguments(train, algos=("ppo", "dqn", "qr-dqn", "recurrent-ppo", "classifier"))
    train.set_defaults(run=_train)
    cmp = sub.add_parser("compare", help="learned agents and baselines on the held-out suites, paired")
    cmp.add_argument("--out", type=Path, required=True, help="output directory (resumable)")
    cmp.add_argument("--policy", default=None, help="comma-separated policies (default: shipped agents + baselines)")
    cmp.add_argument("--suites", default=None, help="comma-separated suites (default: all held-out suites)")
    cmp.add_argument("--episodes", default=None,
                     help="N: the first N episodes of each suite; N,SUITE=M: M of SUITE, N of the others")
    cmp.add_argument("--figure-episodes", type=int, default=None,
                     help="episodes of each selection suite in the trade-off figure, and of test in the per-seed IQM "
                     "(default: as test)")
    cmp.add_argument("--runs", default=None, help="comma-separated training run dirs: learning curves, seed IQM")
    cmp.add_argument("--no-sweep", action="store_true", help="skip the trade-off figure (success against latency on the selection data)")
    cmp.add_argument("--workers", type=int, default=2)
    cmp.add_argument("--full-play", action="store_true",
                     help="play every policy's whole episode anew (default: record once, replay the releases)")
    cmp.set_defaults(run=_compare)
    paper = sub.add_parser("paper", help="run the paper experiment and write its report")
    paper.add_argument("--out", type=Path, default=Path("results"), help="output directory (default: results)")
    _add_version(paper)
    paper.set_defaults(run=_paper)
    for command, (_, help_text) in DELEGATED.items():
        sub.add_parser(command, help=help_text, add_help=False)  # --help too is its module's
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run a subcommand and print its figures as JSON (a subcommand that returns text, as ``paper``
    does, prints the text; one that returns (text, exit code), as ``bench`` does, prints the text
    and exits with the code).  A user error (bad input: ValueError; a file that cannot be read,
    written or locked, or a worker process lost: OSError) prints one line naming it and exits with
    2, argparse's code for a bad command line; anything else is a bug and keeps its traceback."""
    parser = build_parser()
    args, rest = parser.parse_known_args(argv)
    if args.command in DELEGATED:
        try:
            return _delegate(args.command, rest)
        except (ValueError, OSError) as err:
            print(f"handover {args.command}: error: {err}", file=sys.stderr)
            return USAGE_ERROR_EXIT
    if rest:
        parser.error(f"unrecognized arguments: {' '.join(rest)}")
    try:
        figures = args.run(args)
    except (ValueError, OSError) as err:
        print(f"handover {args.command}: error: {err}", file=sys.stderr)
        return USAGE_ERROR_EXIT
    figures, code = figures if isinstance(figures, tuple) else (figures, 0)
    if isinstance(figures, str):
        print(figures)
    else:
        json.dump(figures, sys.stdout, indent=2)
        sys.stdout.write("\n")
    return code


if __name__ == "__main__":
    raise SystemExit(main())
