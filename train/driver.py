"""The RL set-up's training budget in one resumable command: seeds x algorithms, thresholds, export, report, ablation.

    handover campaign train --algos ppo,dqn,recurrent-ppo --seeds 0,1,2,3,4 --steps 500000 --out runs/i19 --background
    handover campaign decide --out runs/i19 [--episodes 200]
    handover campaign export --out runs/i19 --algos ppo,dqn,recurrent-ppo [--agents-dir train/agents]
    handover campaign report --out runs/i19 --reference gmm-bayes=0.40 --reference never=0.27 ...
    handover campaign ablation --algo dqn --seed 0 --steps 500000 --out runs/i19-ablation --background
    handover campaign ablation --configs replay --algo ppo --seed 0 --steps 1000000 --out runs/replay-ablation \
        --variants no-asymmetric-critic,window-10,window-25,frame-stack-16,forces-history-25,raw-electrodes-5,small-batches
    handover campaign train --configs replay --algos ppo,dqn,qr-dqn,recurrent-ppo --seeds 0,1,2,3,4 \
        --steps 1000000 --out runs/replay --background     # on recordings (train/configs/replay/)

* ``train``: every (algorithm, seed) one after the other (one run at a time: each run's vector env
  and validation pool use the cores) into ``OUT/<algo>/seed-S`` with ``train.training_run.train_one_run`` and the
  algorithm's ``CONFIGS`` file, 200 validation episodes at each selection point on the run's pool.
  Restarted with the same arguments it skips the finished runs and resumes the others from their
  last checkpoint.  One driver at a time per ``OUT`` (``OUT/run.lock``; a second is refused, naming
  the first).  ``--background`` detaches the same command, with ``OUT`` resolved once (log
  ``OUT/driver.log``, pid ``OUT/driver.pid``), and returns once the detached driver holds
  ``OUT``'s lock; a start that fails is reported here, exit 2.  Each training session appends its
  figures to ``OUT/sessions.jsonl``: wall time, env steps/s and the shares of its time in
  rollouts, learner and evaluation (taken from the run's ``train.json``, so a kill between the
  two is made good on the next start).
* ``--configs replay`` (``train``, ``ablation``): the configs of training on recordings
  (``REPLAY_CONFIGS``; their ablation removes ``REPLAY_ABLATIONS``' items); their runs write the
  decision file with ``best.zip`` at each selection (``train.replay_selection``), so ``decide``
  finds them current.
* ``decide``: each run's ``best.zip`` gets its decision threshold chosen on validation
  (``train.decision``), holding the run's lock; skipped where its decision file records this
  zip's SHA-256, chosen again where it is missing, unreadable, or records another zip's.
* ``export``: per algorithm, the seed whose decided validation success is highest (ties: fewer
  false releases) is copied to ``train/agents/<algo>.zip`` with its ``.decision.json``: the shipped
  agent the harness plays by name.
* ``report``: ``OUT/report.md`` / ``.json``: per algorithm the seeds' decided validation success,
  rliable's IQM with its 95 % interval, the runs' time figures; ``OUT/learning_curves.png``
  (``train.curves``) with the ``--reference`` lines (validation figures of GMM-Bayes, the
  classifier, ``never``: ``handover eval --suite validation``, since ``train`` does not import the
  baselines).
* ``ablation``: the algorithm's config with each of the RL set-up's items 1-3 (gamma = 1, the
  shaping, the exploration; ``train.training_run``) removed in turn
  (``ABLATIONS``), one seed each, trained and decided like the full set-up; item 4 (the decision
  rule) is the full run's argmax against its threshold.  With ``--configs replay`` the items are
  ``REPLAY_ABLATIONS``': the shaping, the critic, the normalisation, the data's size, the earlier
  evidence (windows, frame stack, the forces' history, the raw electrodes) and the batches;
  ``--variants`` trains only those named (and the full config).  ``OUT/ablation.md`` / ``.json``:
  each variant's decided validation objective, success, false release, drop and median latency.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import yaml

from handover_gym.objective import choice_key
from handover_gym.run_files import LOCK_HOLDER_FILE, run_lock
from train import ENV_ID
from train.agent_policy import SB3_ALGOS
from train.config import load_config
from train.training_run import BEST_FILE, CONFIG_DIR, INFO_FILE, TRAIN_SECTION, parse_seeds, train_one_run

CONFIGS = {"ppo": CONFIG_DIR / "ppo.yml", "dqn": CONFIG_DIR / "dqn_release_time.yml",
           "recurrent-ppo": CONFIG_DIR / "recurrent_ppo.yml"}
SESSIONS, LOG, PID = "sessions.jsonl", "driver.log", "driver.pid"
SEED_DIR = re.compile(r"seed-(\d+)")  # a run's folder: OUT/<algo>/seed-S
# the detached driver: this module's main (not `python -m train.driver`, the deprecated alias)
DETACHED = "import sys; from train.driver import main; raise SystemExit(main(sys.argv[1:]))"
BACKGROUND_START_S = 120.0  # how long a detached driver may take to hold OUT's lock (imports: 10-40 s loaded)


def _without_objective(env: dict, settings: dict, algo: str) -> None:  # item 1
    env["gamma"] = 0.995
    settings["normalize"] = False


def _without_shaping(env: dict, settings: dict, algo: str) -> None:  # item 2
    env["env_wrapper"] = "train.wrappers.CollapseAfterRelease"
    settings["asymmetric_critic"] = False


def _without_exploration(env: dict, settings: dict, algo: str) -> None:  # item 3: the v1 set-up's exploration
    if algo == "dqn":
        settings["release_time_max_step"] = 800
        env.pop("n_steps", None)
    else:
        settings["release_prior"] = 0.02


ABLATIONS = {"full": None, "no-objective": _without_objective, "no-shaping": _without_shaping,
             "no-exploration": _without_exploration}

# training on recordings (train/configs/replay/): the four algorithms, and the items its
# ablation removes one at a time (one seed each; the decision rule is the full run's argmax)
REPLAY_CONFIGS = {"ppo": CONFIG_DIR / "replay" / "ppo.yml", "dqn": CONFIG_DIR / "replay" / "dqn.yml",
                  "qr-dqn": CONFIG_DIR / "replay" / "qrdqn.yml",
                  "recurrent-ppo": CONFIG_DIR / "replay" / "recurrent_ppo.yml"}


def _setting(key: str, value):
    def change(env: dict, settings: dict, algo: str) -> None:
        settings[key] = value
    return change


def _sees(observation: str | None = None, window: int | None = None, frame_stack: int | None = None):
    """A variant that changes what the policy sees: the observation mode, its window (samples at
    100 Hz), the frame stack.  A window mode (``forces``, ``raw``) trains without the asymmetric
    critic, whose privileged columns extend a flat observation only (``train.critic``): read it
    against ``no-asymmetric-critic`` as well as ``full``."""
    def change(env: dict, settings: dict, algo: str) -> None:
        kwargs = env.setdefault("env_kwargs", {})
        if observation is not None:
            kwargs["observation"] = observation
            if observation != "features":
                settings["asymmetric_critic"] = False
        if window is not None:
            kwargs["window"] = window
        if frame_stack is not None:
            env["frame_stack"] = frame_stack
    return change


# the learners' shapes before the replay configs took large batches (PPO: 512-sample minibatches,
# 10 epochs; DQN and QR-DQN: 64-sample batches, 64 gradient steps per 256 transitions as 2 per 8)
SMALL_BATCHES = {"ppo": {"batch_size": 512, "n_epochs": 10}, "recurrent-ppo": {"batch_size": 512, "n_epochs": 10},
                 "dqn": {"batch_size": 64, "gradient_steps": 64}, "qr-dqn": {"batch_size": 64, "gradient_steps": 64}}


def _small_batches(env: dict, settings: dict, algo: str) -> None:
    env.update(SMALL_BATCHES[algo])


# the shaping items set each potential in turn (the configs differ: PPO's trains unshaped, the
# others on the exact label); then the earlier evidence (longer windows of the paper's features,
# a longer frame stack, the forces' own history, where the load moving to the person shows as
# ᴮf falling, and the raw electrodes) and the learner's batches; a variant that leaves its
# algorithm's config as it is is left out
REPLAY_ABLATIONS = {"full": None, "no-shaping": _setting("replay_shaping", "none"),
                    "exact-shaping": _setting("replay_shaping", "exact"),
                    "receiver-can-carry-label": _setting("replay_shaping", "receiver-can-carry"),
                    "no-asymmetric-critic": _setting("asymmetric_critic", False),
                    "no-normalisation": _setting("normalize", False),
                    "500-episodes": _setting("replay_episodes", 500),
                    "window-10": _sees(window=10), "window-25": _sees(window=25),
                    "frame-stack-16": _sees(frame_stack=16),
                    "forces-history-25": _sees(observation="forces", window=25, frame_stack=1),
                    "raw-electrodes-5": _sees(observation="raw", window=5, frame_stack=1),  # 20 samples: 15 GB of inputs
                    "small-batches": _small_batches}
CONFIG_SETS = {"real": (CONFIGS, ABLATIONS), "replay": (REPLAY_CONFIGS, REPLAY_ABLATIONS)}


def _algos(text: str, configs: str | None = None) -> list[str]:
    """The algorithm names of ``text``: of ``SB3_ALGOS``, or of those the config set ``configs``
    trains (``CONFIG_SETS``)."""
    known = SB3_ALGOS if configs is None else tuple(CONFIG_SETS[configs][0])
    algos = [a for a in text.split(",") if a]
    bad = sorted(set(algos) - set(known))
    if bad or not algos:
        raise ValueError(f"algos must be comma-separated names of {known}"
                         f"{'' if configs is None else f' (--configs {configs})'}, got {text!r}")
    return algos


def _finished(run: Path, steps: int) -> bool:
    return (run / INFO_FILE).exists() and json.loads((run / INFO_FILE).read_text())["steps"] >= steps


def _record_session(out: Path, run: Path) -> dict | None:
    """The last session of ``run`` (its ``train.json``) in ``OUT/sessions.jsonl``, appended unless it
    is there already: a driver killed after ``train`` returned and before this ran loses nothing."""
    from train.runlog import read_log

    if not (run / INFO_FILE).exists():
        return None
    info = json.loads((run / INFO_FILE).read_text())
    record = {"run": str(run.relative_to(out)), "algo": info["algo"], "seed": info["seed"], "steps": info["steps"],
              "wall_s": info["wall_s_this_session"], "env_steps_per_s": info["env_steps_per_s"],
              "time_shares": info["time_shares"], "best_objective": info["best_objective"]}
    if record in read_log(out / SESSIONS):
        return None
    with (out / SESSIONS).open("a") as f:
        f.write(json.dumps(record) + "\n")
    return record


def train_runs(out: Path, runs: list[tuple[str, int, Path, Path]], steps: int) -> list[dict]:
    """Train (or resume, or skip when finished) each ``(algo, seed, run dir, config)``; each session's
    figures appended to ``OUT/sessions.jsonl``."""
    done = []
    for algo, seed, run, config in runs:
        if not _finished(run, steps):
            train_one_run(algo, seed, steps, run, config)
        if (record := _record_session(out, run)) is not None:
            done.append(record)
    return done


def seed_dirs(out: Path, algo: str) -> list[Path]:
    """``OUT/<algo>/seed-S`` in seed order; another folder there (``seed-0.bak``) is no run: named
    in a warning and left out."""
    folders = sorted(p for p in (out / algo).glob("seed-*") if p.is_dir())
    strays = [p.name for p in folders if not SEED_DIR.fullmatch(p.name)]
    if strays:
        warnings.warn(f"{out / algo}: {strays} are not run folders (seed-<integer>); left out")
    return sorted((p for p in folders if SEED_DIR.fullmatch(p.name)), key=lambda p: int(p.name.split("-")[1]))


def check_runs_dir(out: Path) -> None:
    """Refuse an ``--out`` that holds no run (``OUT/<algo>/seed-S``): a mistyped folder is an error,
    not an empty report."""
    if not out.is_dir():
        raise ValueError(f"--out {out}: no such directory")
    if not any(seed_dirs(out, algo) for algo in SB3_ALGOS):
        raise ValueError(f"--out {out}: holds no run (no {'|'.join(SB3_ALGOS)}/seed-S folder)")


def _decision_is_current(best: Path, algo: str) -> bool:
    """Whether ``best``'s decision file is readable and records ``best``'s own SHA-256."""
    from train.agent_policy import read_decision

    try:
        decision = read_decision(best, algo)
    except ValueError:  # cut short, or chosen for another zip: chosen again
        return False
    return decision is not None and decision.get("model_sha256") is not None


def decide(out: Path, episodes: int) -> dict:
    """Each run's threshold (``train.decision``) where it has no current one, each chosen holding
    the run's lock (a training of the run is refused meanwhile, and refuses this): ``{run: decision}``."""
    from train.decision import choose_threshold

    chosen = {}
    for algo in SB3_ALGOS:
        for run in seed_dirs(out, algo):
            best = run / BEST_FILE
            if not best.exists():
                continue
            with run_lock(run):
                if not _decision_is_current(best, algo):
                    chosen[str(run)] = choose_threshold(algo, best, episodes)
    return chosen


def decided(run: Path, algo: str) -> dict | None:
    """The run's checked decision file (``train.agent_policy.read_decision``: an error names the file), None without one."""
    from train.agent_policy import read_decision

    return read_decision(run / BEST_FILE, algo)


def export(out: Path, algos: list[str], agents_dir: Path) -> dict:
    """Per algorithm, the decided seed of the best validation objective (``handover_gym.objective``)
    copied as the shipped agent."""
    from train.agent_policy import decision_path

    exported = {}
    for algo in algos:
        scored = [(run, d["validation"]) for run in seed_dirs(out, algo) if (d := decided(run, algo))]
        if not scored:
            raise ValueError(f"{out / algo}: no run with a decision file (run `decide` first)")
        run, figures = max(scored, key=lambda run_figures: choice_key(run_figures[1]))
        agents_dir.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(run / BEST_FILE, agents_dir / f"{algo}.zip")
        shutil.copyfile(decision_path(run / BEST_FILE), decision_path(agents_dir / f"{algo}.zip"))
        exported[algo] = {"run": str(run), "validation_objective": figures["objective"],
                          "validation_success": figures["success_rate"]}
    return exported


def _sessions(out: Path) -> list[dict]:
    from train.runlog import read_log

    return read_log(out / SESSIONS)


def _time_figures(records: list[dict]) -> dict:
    """A run's figures summed over its sessions (shares weighted by each session's wall time)."""
    wall = sum(r["wall_s"] for r in records)
    shares = {k: sum(r["time_shares"][k] * r["wall_s"] for r in records) / max(wall, 1e-9)
              for k in ("rollouts", "learner", "evaluation")}
    return {"wall_s": wall, "env_steps_per_s": float(np.mean([r["env_steps_per_s"] for r in records])),
            "time_shares": shares}


def report(out: Path, references: dict[str, float]) -> dict:
    """``OUT/report.md`` / ``.json`` and ``OUT/learning_curves.png`` (module docstring)."""
    from train.curves import iqm_intervals, plot_learning_curves

    sessions = _sessions(out)
    algos = [a for a in SB3_ALGOS if seed_dirs(out, a)]
    result, scores = {"references": references, "algos": {}}, {}
    for algo in algos:
        runs = {}
        for run in seed_dirs(out, algo):
            decision = decided(run, algo)
            records = [r for r in sessions if r["run"] == str(run.relative_to(out))]
            runs[run.name] = {"decided_objective": decision and decision["validation"]["objective"],
                              "decided_success": decision and decision["validation"]["success_rate"],
                              "threshold": decision and decision["threshold"],
                              "argmax_success": decision and decision["argmax"]["success_rate"],
                              **(_time_figures(records) if records else {})}
        result["algos"][algo] = {"runs": runs}
        values = [r["decided_success"] for r in runs.values() if r["decided_success"] is not None]
        if values:
            scores[algo] = np.asarray(values)
    for algo, iqm in (iqm_intervals(scores) if scores else {}).items():
        result["algos"][algo]["iqm"] = iqm
    plot_learning_curves({algo: out / algo for algo in algos}, out / "learning_curves.png", references)
    # in success, the unit of the learning curves and their reference lines; the objective beside it
    lines = ["| algorithm | seeds decided | IQM validation success [95 % CI] | per seed: success (objective) | "
             "mean env steps/s |", "| --- | --- | --- | --- | --- |"]
    for algo in algos:
        entry = result["algos"][algo]
        iqm = entry.get("iqm")
        speeds = [r["env_steps_per_s"] for r in entry["runs"].values() if "env_steps_per_s" in r]
        interval = f"{iqm['iqm']:.3f} [{iqm['ci95'][0]:.3f}, {iqm['ci95'][1]:.3f}]" if iqm else "-"
        per_seed = ", ".join(f"{r['decided_success']:.3f} ({r['decided_objective']:.3f})" for r in entry["runs"].values()
                             if r["decided_success"] is not None)
        speed = f"{np.mean(speeds):.0f}" if speeds else "-"
        lines.append(f"| {algo} | {iqm['runs'] if iqm else 0} | {interval} | {per_seed} | {speed} |")
    lines += [""] + [f"- reference {name}: {value:.3f}" for name, value in references.items()]
    (out / "report.md").write_text("\n".join(lines) + "\n")
    (out / "report.json").write_text(json.dumps(result, indent=1) + "\n")
    return result


def ablation_configs(algo: str, out: Path, config_set: str = "real") -> dict[str, Path]:
    """``{variant: config path}``: the algorithm's config, and each of the set's ablation items
    (``CONFIG_SETS``: ``ABLATIONS``, ``REPLAY_ABLATIONS``) removed; an item that changes nothing
    in this algorithm's config (its setting already so) is left out."""
    base, items = CONFIG_SETS[config_set]
    configs = {}
    for variant, remove in items.items():
        data = yaml.safe_load(base[algo].read_text())
        if remove is not None:
            remove(data[ENV_ID], data.setdefault(TRAIN_SECTION, {}), algo)
        path = out / "configs" / f"{variant}.yml"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(yaml.safe_dump(data))
        if remove is not None and load_config(algo, path) == load_config(algo, configs["full"]):
            path.unlink()  # the item is already so in this algorithm's config
            continue
        configs[variant] = path
    return configs


def _variants(text: str | None, config_set: str) -> list[str] | None:
    """``--variants``: comma-separated names of the config set's ablation items (None: all)."""
    if text is None:
        return None
    known = tuple(CONFIG_SETS[config_set][1])
    variants = [v for v in text.split(",") if v]
    bad = sorted(set(variants) - set(known))
    if bad or not variants:
        raise ValueError(f"variants must be comma-separated names of {known} (--configs {config_set}), got {text!r}")
    return variants


def _ablation_row(figures: dict, full: dict | None) -> str:
    latency = figures["latency_median_s"]
    change = "" if full is None else f"{figures['objective'] - full['objective']:+.3f}"
    return (f"| {figures['objective']:.3f} | {change} | {100 * figures['success_rate']:.1f} % | "
            f"{100 * figures['false_release_rate']:.1f} % | {100 * figures['drop_rate']:.1f} % | "
            f"{'-' if latency is None else f'{latency:.2f} s'} |")


def ablation(algo: str, seed: int, steps: int, out: Path, episodes: int, config_set: str = "real",
             variants: list[str] | None = None) -> dict:
    """Train and decide every variant (``OUT/<variant>/<algo>/seed-S``; ``variants``: only those and
    the full config); ``OUT/ablation.md`` / ``.json``: each variant's decided validation figures
    (``handover_gym.objective.rule_figures``), the full run's argmax as ``no-decision-rule``."""
    rows = {}
    for variant, config in ablation_configs(algo, out, config_set).items():
        if variants is not None and variant != "full" and variant not in variants:
            continue
        root = out / variant
        run = root / algo / f"seed-{seed}"
        root.mkdir(parents=True, exist_ok=True)
        train_runs(root, [(algo, seed, run, config)], steps)
        decide(root, episodes)
        decision = decided(run, algo)
        rows[variant] = decision["validation"]
        if variant == "full":
            rows["no-decision-rule"] = decision["argmax"]
    lines = ["| variant | validation objective (decided; no-decision-rule: argmax) | change from full | success | "
             "false release | drop | median latency |", "| --- | --- | --- | --- | --- | --- | --- |"]
    lines += [f"| {v} " + _ablation_row(f, None if v == "full" else rows["full"]) for v, f in rows.items()]
    (out / "ablation.md").write_text("\n".join(lines) + "\n")
    (out / "ablation.json").write_text(json.dumps({"algo": algo, "seed": seed, "steps": steps, "variants": rows},
                                                  indent=1) + "\n")
    return rows


def _references(items: list[str]) -> dict[str, float]:
    references = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            references[name] = float(value)
        except ValueError:
            raise ValueError(f"--reference must be NAME=VALUE (a validation success), got {item!r}") from None
        if not sep or not name or not 0.0 <= references[name] <= 1.0:  # NaN fails the range too
            raise ValueError(f"--reference must be NAME=VALUE with VALUE a validation success in [0, 1], "
                             f"got {item!r}")
    return references


def _one_seed(text: str) -> int:
    """``--seed`` of ``ablation``: one seed (``train.training_run.parse_seeds``'s rules)."""
    seeds = parse_seeds(text)
    if len(seeds) != 1:
        raise ValueError(f"--seed must be one seed, got {text!r}")
    return seeds[0]


def _check_counts(args: argparse.Namespace) -> None:
    """``--steps`` and ``--episodes``, checked before any work (and before a background start)."""
    from train.episodes import validation_scenarios

    if getattr(args, "steps", None) is not None and args.steps < 1:
        raise ValueError(f"--steps must be an integer >= 1, got {args.steps}")
    if getattr(args, "episodes", None) is not None:
        try:
            validation_scenarios(episodes=args.episodes)
        except ValueError as err:
            raise ValueError(f"--{err}") from None


def _background(argv: list[str], out: Path) -> int:
    """The same command, without ``--background`` and with ``--out`` the absolute ``out``, detached;
    returns its pid (in ``OUT/driver.pid``) once it holds ``OUT``'s lock.  A detached driver that
    ends first (refused, failed) is a ValueError with its log's last line; ``OUT`` in use by
    another driver is refused before anything starts."""
    out.mkdir(parents=True, exist_ok=True)
    with run_lock(out):  # RunDirectoryInUse now, not in the detached driver's log
        pass
    command = [sys.executable, "-c", DETACHED, *(a for a in argv if a != "--background"), "--out", str(out)]
    with (out / LOG).open("a") as log:
        start = log.tell()
        process = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                                   cwd=Path(__file__).resolve().parents[1])
    holder, deadline = out / LOCK_HOLDER_FILE, time.monotonic() + BACKGROUND_START_S
    while not (holder.exists() and holder.read_text().startswith(f"pid {process.pid} ")):
        if process.poll() is not None:
            with (out / LOG).open() as log:
                log.seek(start)
                lines = log.read().strip().splitlines()
            raise ValueError(f"the background driver ended at its start (exit {process.returncode}): "
                             f"{lines[-1] if lines else 'no output'} (log: {out / LOG})")
        if time.monotonic() > deadline:
            process.kill()
            raise ValueError(f"the background driver did not start within {BACKGROUND_START_S:.0f} s "
                             f"(log: {out / LOG})")
        time.sleep(0.2)
    (out / PID).write_text(f"{process.pid}\n")
    return process.pid


def build_parser(prog: str | None = None) -> argparse.ArgumentParser:
    """``handover campaign``'s command line: its five subcommands."""
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name in ("train", "ablation"):
        p = sub.add_parser(name)
        p.add_argument("--seeds" if name == "train" else "--seed", required=True)
        p.add_argument("--steps", type=int, required=True)
        p.add_argument("--out", type=Path, required=True)
        p.add_argument("--background", action="store_true", help="detach; log in OUT/driver.log")
        p.add_argument("--algos" if name == "train" else "--algo", required=True)
        p.add_argument("--configs", choices=tuple(CONFIG_SETS), default="real",
                       help="the real env's configs (train/configs/) or training on recordings' (train/configs/replay/)")
        if name == "ablation":
            p.add_argument("--episodes", type=int, default=200, help="validation episodes of each threshold choice")
            p.add_argument("--variants", default=None, help="comma-separated ablation items (default: all of the "
                           "config set's); the full config is always trained")
    p = sub.add_parser("decide")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--episodes", type=int, default=200)
    p = sub.add_parser("export")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--algos", default=",".join(SB3_ALGOS))
    p.add_argument("--agents-dir", type=Path, default=Path(__file__).resolve().parent / "agents")
    p = sub.add_parser("report")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--reference", action="append", default=[], help="NAME=VALUE: a validation success line")
    return parser


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(prog).parse_args(argv)
    args.out = args.out.resolve()  # once: the background driver and this one name the same folder
    try:
        if args.command == "train":  # checked before a background start, so that a bad value fails here
            _algos(args.algos, args.configs)
            parse_seeds(args.seeds)
        elif args.command == "ablation":
            _algos(args.algo, args.configs)
            _one_seed(args.seed)
            _variants(args.variants, args.configs)
        elif args.command == "report":
            _references(args.reference)
        elif args.command == "export":
            _algos(args.algos)
        _check_counts(args)
        if args.command in ("decide", "export", "report"):
            check_runs_dir(args.out)
        if getattr(args, "background", False):
            result = {"background_pid": _background(argv, args.out), "log": str(args.out / LOG)}
        elif args.command in ("train", "ablation"):
            args.out.mkdir(parents=True, exist_ok=True)
            with run_lock(args.out):  # one driver per OUT
                if args.command == "train":
                    algos, seeds = _algos(args.algos, args.configs), parse_seeds(args.seeds)
                    configs = CONFIG_SETS[args.configs][0]
                    result = train_runs(args.out, [(a, s, args.out / a / f"seed-{s}", configs[a])
                                                   for a in algos for s in seeds], args.steps)
                else:
                    result = ablation(_algos(args.algo, args.configs)[0], _one_seed(args.seed), args.steps, args.out,
                                      args.episodes, args.configs, _variants(args.variants, args.configs))
        elif args.command == "decide":
            result = decide(args.out, args.episodes)
        elif args.command == "export":
            result = export(args.out, _algos(args.algos), args.agents_dir)
        else:
            result = report(args.out, _references(args.reference))
    except (ValueError, OSError) as err:  # OSError: RunDirectoryInUse, WorkerProcessLost, a file that cannot be read
        print(f"train.driver: {err}", file=sys.stderr)
        return 2
    print(json.dumps(result, indent=1, default=str))
    return 0


if __name__ == "__main__":  # the command of the previous layout, for one release
    from handover_gym.moved_modules import warn_old_command

    warn_old_command("handover campaign")
    raise SystemExit(main())
