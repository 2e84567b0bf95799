"""The evaluation harness: release policies played on a fixed scenario suite, episode by episode.

``evaluate`` plays every policy on every scenario of a suite and writes, in its output directory:

=======================  ==============================================================================
file                     content
=======================  ==============================================================================
run.json                 what the run is (suite size and checksum, policy names, seed, env kwargs, and
                         each policy's model and decision files with their SHA-256); written first
                         (atomically), checked on resume
run.lock                 held (``filelock``) while a run plays into the directory: a second run at
                         the same time is refused, naming the holder written in run.lock.holder
episodes.jsonl           one JSON record per finished episode (``play_episode``), appended and flushed
                         as each episode ends, in the order they finish
episodes.dropped.jsonl   the lines a resume took out of episodes.jsonl (no complete record of this run:
                         cut short, written by hand, an older record format), appended before the rewrite
summary.json             per policy: outcome rates with Wilson 95 % intervals, latency, peak force
summary.md               the same as a Markdown table, one row per policy
=======================  ==============================================================================

Episode ``i`` of the suite is played with seed ``seed + i`` by every policy, so all policies face
the same episodes (same grasp, same sensor noise).  An interrupted run is resumed by calling
``evaluate`` again with the same arguments: finished episodes are read back, not replayed.
Every record read back is checked (``_check_record``): a line that is not a complete record of
this run's episode is moved from ``episodes.jsonl`` to ``episodes.dropped.jsonl`` and its
episode played again.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import os
import time
import warnings
from pathlib import Path
from typing import Callable

import numpy as np
from tqdm import tqdm

from eval.backends import BACKENDS, run_local, run_ray
from eval.statistics import median, number_cell, percent_cell, rate_with_ci
from handover_gym import replay
from handover_gym.env import ShadowHandoverEnv
from handover_gym.observations import DEFAULT_WINDOW
from handover_gym.objective import TRUNCATED, episode_value
from handover_gym.outcome import STATUSES, SUCCESS_STATUSES, Outcome
from handover_gym.run_files import run_lock, write_atomically
from handover_gym.scenarios import Scenario
from handover_gym.vector import available_cores
from train.cluster import check_ray_address

OUTCOME_FIGURES = tuple(f.name for f in dataclasses.fields(Outcome) if f.name != "status")
RATE_STATUSES = STATUSES + (TRUNCATED,)  # every outcome status, and truncated
PULL_ONLY_RATES = ("missed_handover_rate",)  # over the episodes with a pull, not all episodes

RUN_FILE, EPISODES_FILE, SUMMARY_FILE, SUMMARY_MD_FILE = "run.json", "episodes.jsonl", "summary.json", "summary.md"
DROPPED_FILE = "episodes.dropped.jsonl"  # the lines taken out of episodes.jsonl on resume, appended
RECORD_KEYS = ("index", "policy", "seed", "scenario", "has_pull", "status", *OUTCOME_FIGURES,
               "truncation_reason", "steps", "wall_s")  # the keys of a ``play_episode`` record


def worker_processes(requested: int, tasks: int) -> int:
    """How many worker processes play ``tasks`` episodes: ``requested``, capped at the cores
    available (each process holds an env and its policies -- hundreds of MiB, torch most of it;
    measured: docs/reliability.md, the ``--workers`` row -- and keeps one core busy) and at ``tasks``."""
    return max(1, min(requested, available_cores(), tasks))


def play_episode(env: ShadowHandoverEnv, policy, scenario: Scenario, seed: int, index: int | None = None) -> dict:
    """Play one episode of ``scenario`` with ``policy`` and return its JSON-able record.

    The env is reset with ``seed`` and the scenario, then ``policy.reset()`` is called, then
    ``policy.act(observation)`` drives ``env.step`` until the episode is terminated or truncated.
    The record holds ``index`` (the scenario's place in its suite, as given), ``policy`` (its
    ``name``), ``seed``, ``scenario`` (its dict), ``has_pull``, ``status`` (the outcome's status,
    or ``"truncated"`` when the physics became unstable), every outcome figure (``time_s``,
    ``release_time_s``, ``pull_onset_s``, ``latency_s``, ``peak_force_N``, ``object_fell``,
    ``pulled_out``; for a truncated episode only ``time_s`` is set, the others are None),
    ``truncation_reason`` (None unless truncated), ``steps`` (env steps) and ``wall_s`` (seconds
    of wall-clock time, reset included).
    """
    started_s = time.perf_counter()
    observation, _ = env.reset(seed=seed, options={"scenario": scenario})
    policy.reset()
    steps = 0
    while True:
        observation, _, terminated, truncated, info = env.step(policy.act(observation))
        steps += 1
        if terminated or truncated:
            break
    if truncated:
        figures = dict.fromkeys(OUTCOME_FIGURES)
        figures["time_s"] = info["time_s"]
        status = TRUNCATED
    else:
        figures = {key: info["outcome"][key] for key in OUTCOME_FIGURES}
        status = info["outcome"]["status"]
    return {"index": index, "policy": policy.name, "seed": seed, "scenario": scenario.to_dict(),
            "has_pull": scenario.pull is not None, "status": status, **figures,
            "truncation_reason": info.get("truncation_reason"), "steps": steps,
            "wall_s": time.perf_counter() - started_s}


def _default_policy_factory(name: str):
    from eval.policies import make_policy

    return make_policy(name)


def observation_kwargs(policy, env_kwargs: dict) -> dict:
    """The env arguments of what ``policy`` sees: a learned agent's own, as it was trained
    (``AgentPolicy.observation_kwargs``, from its decision file), else ``env_kwargs``' (the
    defaults where it names none)."""
    own = getattr(policy, "observation_kwargs", None) or {}
    return {"observation": own.get("observation", env_kwargs.get("observation", "features")),
            "window": own.get("window", env_kwargs.get("window", DEFAULT_WINDOW))}


class _EpisodeRunner:
    """One env per observation the policies see (``observation_kwargs``) and one policy per name,
    built once, playing (policy name, index, scenario, seed) tasks; lives in the evaluating
    process (one worker) or in each worker process."""

    def __init__(self, env_kwargs: dict, policy_factory: Callable | None, policy_names: list[str]):
        factory = policy_factory or _default_policy_factory
        self.policies = {name: factory(name) for name in policy_names}
        self.envs: dict[tuple, ShadowHandoverEnv] = {}
        self.env_of = {}
        for name, policy in self.policies.items():
            seen = observation_kwargs(policy, env_kwargs)
            key = tuple(sorted(seen.items()))
            if key not in self.envs:
                self.envs[key] = ShadowHandoverEnv(**{**env_kwargs, **seen})
            self.env_of[name] = self.envs[key]

    def __call__(self, task: tuple[str, int, Scenario, int]) -> dict:
        name, index, scenario, seed = task
        return play_episode(self.env_of[name], self.policies[name], scenario, seed, index)


# -- the harness by replay ---------------------------------------------------------------------
# The harness by replay: each episode recorded once, every policy scored on it.
#
# Until a policy releases, its episode is the never-release rollout (``handover_gym.replay``).  So
# for one episode of a suite: record it once (observations, snapshots), let every policy act on the
# recorded observation sequence (``release_step``: a stateful policy runs over it as over the env's,
# ``reset`` then one ``act`` per observation; PPO, DQN, QR-DQN and the classifier score it in one
# batched pass with the same bits), and play only each policy's release, from the nearest snapshot.  A
# policy that never releases ends with the recorded end.  Every record equals ``play_episode``'s
# for the same policy, scenario and seed (status, every outcome figure, truncation, steps); only
# ``wall_s`` differs: the policy's scoring and branch, plus its share of the recording (the
# recording's time over the policies scored on it).
#
# ``oracle`` (``ORACLE``) is a privileged reference, not a policy: it releases at the first step whose
# exact label (``replay.label``) is a handover, the earliest right release, and holds when there is
# none.  It reads the simulator's outcome of every release, so it is the ceiling of a suite; only
# the replay harness plays it, its rows are marked privileged (``policy_label``), and nothing that
# learns or selects (``train``) may read it.

ORACLE = "oracle"


def policy_label(name: str) -> str:
    """A policy's name in a table: the oracle's marked privileged."""
    return f"{name} (privileged)" if name == ORACLE else name


def release_step(policy, observations) -> int | None:
    """The first step at which ``policy`` releases on an episode's ``observations`` (None: never).

    A ``batchable`` policy (PPO, DQN, QR-DQN, the classifier: ``train.batch_invariant``) gives its
    actions over the whole sequence in one batched pass (``actions_over``), the bits of its ``act``;
    any other is reset and acts observation by observation up to its release.  Each action is read
    by the env's own rule (``ShadowHandoverEnv.is_release``: a bad action raises as in play)."""
    steps = len(observations) - 1  # the last observation is the episode's end: no action
    if getattr(policy, "batchable", False):
        actions = policy.actions_over(observations[:steps])
    else:
        policy.reset()
        actions = (policy.act(observations[k]) for k in range(steps))
    for k, action in enumerate(actions):
        if ShadowHandoverEnv.is_release(action):
            return k
    return None


def branch_record(branch: replay.Branch, name: str, index: int | None, seed: int, scenario: dict,
                  wall_s: float) -> dict:
    """``play_episode``'s record of a policy whose episode ended as ``branch``."""
    if branch.status == TRUNCATED:
        figures = dict.fromkeys(OUTCOME_FIGURES)
        figures["time_s"] = branch.time_s
    else:
        figures = {key: branch.outcome[key] for key in OUTCOME_FIGURES}
    return {"index": index, "policy": name, "seed": seed, "scenario": scenario,
            "has_pull": Scenario.from_dict(scenario).pull is not None, "status": branch.status, **figures,
            "truncation_reason": branch.truncation_reason, "steps": branch.steps, "wall_s": wall_s}


class ReplayRunner:
    """One recording env and one policy per name, built once; a task ``(names, index, scenario,
    seed)`` records the episode and returns one record per name (``play_episode``'s)."""

    def __init__(self, env_kwargs: dict, policy_factory: Callable | None, policy_names: list[str]):
        factory = policy_factory or _default_policy_factory
        self.env = replay.recording_env(env_kwargs)
        self.policies = {name: factory(name) for name in policy_names if name != ORACLE}
        # what each policy sees (observation_kwargs): a recording serves every mode and window
        self.seen = {name: observation_kwargs(policy, env_kwargs) for name, policy in self.policies.items()}

    def __call__(self, task: tuple[list[str], int, Scenario, int]) -> list[dict]:
        names, index, scenario, seed = task
        episode = replay.record_episode(self.env, scenario, seed, index)
        observations = {}  # per (mode, window), built once for the policies that see it
        share_s = episode.record_wall_s / len(names)
        records = []
        for name in names:
            started = time.perf_counter()
            if name == ORACLE:
                replay.label(self.env, episode)
                k = episode.oracle_step()
            else:
                seen = (self.seen[name]["observation"], self.seen[name]["window"])
                if seen not in observations:
                    observations[seen] = episode.observations(*seen)
                k = release_step(self.policies[name], observations[seen])
            branch = replay.play_release(self.env, episode, k)
            records.append(branch_record(branch, name, index, seed, episode.scenario,
                                         share_s + time.perf_counter() - started))
        return records


def check_policies(policy_names: list[str], scenario: Scenario, seed: int = 0,
                   policy_factory: Callable | None = None, env_kwargs: dict | None = None) -> None:
    """Build each policy and let it take the first step of ``scenario`` (played with ``seed``);
    raise ValueError naming the policy if it cannot be built, is named otherwise, or fails on
    that step (a model made for other observations, an action the env refuses), so that a bad
    policy fails before a run writes anything or starts a worker."""
    factory = policy_factory or _default_policy_factory
    policies = {}
    for name in policy_names:  # unknown names fail here, not in a worker
        policies[name] = policy = factory(name)
        if policy.name != name:
            raise ValueError(f"policy_factory({name!r}) made a policy named {policy.name!r}")
    for name, policy in policies.items():
        env = ShadowHandoverEnv(**{**(env_kwargs or {}), **observation_kwargs(policy, env_kwargs or {})})
        try:
            observation, _ = env.reset(seed=seed, options={"scenario": scenario})
            try:
                policy.reset()
                env.step(policy.act(observation))
            except Exception as err:  # whatever the policy raises, said in one line naming it
                raise ValueError(f"policy {name!r} fails on the first step of an episode: "
                                 f"{type(err).__name__}: {err}") from err
        finally:
            env.close()


def _run_description(scenarios: list[Scenario], policy_names: list[str], seed: int, env_kwargs: dict,
                     policy_files: dict) -> dict:
    """What ``run.json`` holds; two calls of ``evaluate`` with equal descriptions play the same episodes."""
    suite_json = json.dumps([s.to_dict() for s in scenarios], sort_keys=True)
    return {"suite_size": len(scenarios), "suite_sha256": hashlib.sha256(suite_json.encode()).hexdigest(),
            "policies": list(policy_names), "seed": seed, "env_kwargs": env_kwargs, "policy_files": policy_files}


def _check_policy_files(out_dir: Path, recorded: dict, now: dict) -> None:
    """Raise ValueError naming the file if a policy recorded in ``out_dir`` would now play from
    another model or decision file than the one its episodes were played with (a resume must not
    mix two models' episodes in one run)."""
    for name in recorded.keys() & now.keys():
        for role in recorded[name].keys() | now[name].keys():
            before, after = recorded[name].get(role), now[name].get(role)
            if before != after:
                file = (after or before)["path"]
                state = ("is gone" if after is None else "is new" if before is None else
                         f"has changed (sha256 {before['sha256'][:12]} recorded, {after['sha256'][:12]} now)")
                raise ValueError(f"{out_dir}: policy {name!r} played its episodes with other files: its {role} file "
                                 f"{file} {state}; restore it or use another directory")


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _check_record(record, run: dict, scenario_dicts: list[dict]) -> tuple[str, int] | None:
    """The (policy, index) of a complete ``play_episode`` record of this run, None for anything
    else that is not a record (a number, a dict lacking keys or with values of the wrong type:
    written by hand or cut short).  A complete record of another run's episode raises ValueError."""
    if not isinstance(record, dict) or not set(RECORD_KEYS) <= record.keys():
        return None
    truncated = record["status"] == TRUNCATED
    if (record["status"] not in RATE_STATUSES or not isinstance(record["has_pull"], bool)
            or not isinstance(record["index"], int) or isinstance(record["index"], bool)
            or not _is_number(record["time_s"])
            or not (truncated or _is_number(record["peak_force_N"]))
            or not (record["status"] != "handover" or _is_number(record["latency_s"]))):
        return None
    key = (record["policy"], record["index"])
    if (key[0] not in run["policies"] or key[1] not in range(run["suite_size"])
            or record["seed"] != run["seed"] + key[1] or record["scenario"] != scenario_dicts[key[1]]):
        raise ValueError(f"episode {key} (seed {record['seed']}) is not part of this run")
    return key


def _read_finished(path: Path, run: dict, scenario_dicts: list[dict]) -> dict[tuple[str, int], dict]:
    """The records already in ``episodes.jsonl``, keyed by (policy, index).

    A line that is not a complete record of this run (``_check_record``: a last line cut short by
    an interrupted run, a line written by hand, a record of an older format) is moved from the
    file to ``DROPPED_FILE`` beside it (appended and synced before the file is rewritten), with a
    warning, so that its episode is played again; a missing final newline is added.  A record of another run's
    episode or a repeated (policy, index) raises ValueError.
    """
    if not path.exists():
        return {}
    content = path.read_bytes()
    lines = io.BytesIO(content).readlines()
    finished, good_lines, removed_lines, dropped = {}, [], [], []
    for number, line in enumerate(lines, 1):
        try:
            record = json.loads(line)
        except ValueError:  # not JSON, or not UTF-8
            record = None
        try:
            key = _check_record(record, run, scenario_dicts)
        except ValueError as err:
            raise ValueError(f"{path}, line {number}: {err}") from None
        if key is None:
            if record is not None or number < len(lines):  # not the usual last line cut short
                dropped.append(number)
            removed_lines.append(line if line.endswith(b"\n") else line + b"\n")
            continue
        if key in finished:
            raise ValueError(f"{path}, line {number}: episode {key} is recorded twice")
        finished[key] = record
        good_lines.append(line if line.endswith(b"\n") else line + b"\n")
    backup = path.with_name(DROPPED_FILE)
    if dropped:
        warnings.warn(f"{path}: line(s) {dropped} are not complete episode records (kept in {backup}); "
                      "their episodes are played again")
    if removed_lines:  # kept before the rewrite: a record of an older format is never lost
        with backup.open("ab") as f:
            f.write(b"".join(removed_lines))
            f.flush()
            os.fsync(f.fileno())
    kept = b"".join(good_lines)
    if kept != content:
        write_atomically(path, kept)
    return finished


def summarize_by_policy(records: list[dict], policy_names: list[str]) -> dict:
    """Per policy (in ``policy_names`` order), from its episode records (``play_episode``):

    ``episodes``, ``episodes_with_pull``; ``<status>_rate`` for each of handover, false_release,
    drop, missed_handover, over_force, held and truncated, as ``{"rate", "ci95": [lo, hi],
    "count"}`` (Wilson 95 % interval); ``denominators``: the episode count behind each rate, which
    is all episodes except for ``missed_handover_rate``, taken over the episodes with a pull (its
    rate and interval are None when there is none); ``latency_median_s``, ``latency_p90_s``,
    ``latency_p95_s`` (over handover episodes) and ``peak_force_median_N`` (over episodes that were
    not truncated), None when there are no such episodes; ``objective``: the declared objective,
    the mean episode value (``handover_gym.objective``).
    """
    summary = {}
    for name in policy_names:
        mine = [r for r in records if r["policy"] == name]
        denominators = {f"{status}_rate": len(mine) for status in RATE_STATUSES}
        denominators.update(dict.fromkeys(PULL_ONLY_RATES, sum(r["has_pull"] for r in mine)))
        entry = {"episodes": len(mine), "episodes_with_pull": denominators["missed_handover_rate"]}
        for status in RATE_STATUSES:
            key = f"{status}_rate"
            entry[key] = rate_with_ci(sum(r["status"] == status for r in mine), denominators[key])
        entry["denominators"] = denominators
        latencies_s = [r["latency_s"] for r in mine if r["status"] == "handover"]
        entry["latency_median_s"] = median(latencies_s)
        entry["latency_p90_s"] = float(np.percentile(latencies_s, 90)) if latencies_s else None
        entry["latency_p95_s"] = float(np.percentile(latencies_s, 95)) if latencies_s else None
        entry["objective"] = (sum(episode_value(r["status"], r["latency_s"]) for r in mine) / len(mine)
                              if mine else None)
        entry["peak_force_median_N"] = median([r["peak_force_N"] for r in mine if r["status"] != TRUNCATED])
        summary[name] = entry
    return summary


def success_count(entry: dict) -> int:
    """A policy's successes (``SUCCESS_STATUSES``: handovers and holds) in its ``summarize_by_policy`` entry."""
    return sum(entry[f"{status}_rate"]["count"] for status in SUCCESS_STATUSES)


def summary_markdown(summary: dict) -> str:
    """``summary`` (``summarize_by_policy``) as a Markdown table, one row per policy, with a note on the denominators."""
    rate_keys = [f"{status}_rate" for status in RATE_STATUSES]
    header = (["policy", "episodes"] + [key.removesuffix("_rate").replace("_", " ") for key in rate_keys]
              + ["latency median (s)", "latency p90 (s)", "latency p95 (s)", "peak force median (N)", "objective"])
    lines = [
        "# Evaluation summary",
        "",
        "Rates in % with Wilson 95 % intervals, over all episodes of the suite except *missed handover*, "
        "which is over the episodes with a pull (count in brackets after the policy's episodes). "
        "Latency (release time − pull onset) over handover episodes. Objective: the mean episode value "
        "(handover_gym.objective: +1 a handover less 0.5 per second of latency, +1 held, −1 a failure).",
        "",
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
    ]
    for name, entry in summary.items():
        cells = ([policy_label(name), f"{entry['episodes']} ({entry['episodes_with_pull']} with pull)"]
                 + [percent_cell(entry[key], unit=" %") for key in rate_keys]
                 + [number_cell(entry["latency_median_s"], 3), number_cell(entry["latency_p90_s"], 3),
                    number_cell(entry["latency_p95_s"], 3), number_cell(entry["peak_force_median_N"], 2),
                    number_cell(entry["objective"], 3)])
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


PLAYS = ("full", "replay")  # how ``evaluate`` plays: every episode anew, or recorded once (``ReplayRunner``)


def evaluate(scenarios: list[Scenario], policy_names: list[str], out_dir: Path | str, workers: int | None = 1,
             seed: int = 0, policy_factory: Callable | None = None, env_kwargs: dict | None = None,
             progress: bool = True, backend: str = "local", address: str | None = None,
             play: str = "full") -> dict:
    """Play every policy on every scenario, record each episode, and return the summary.

    Guarantees:

    * Episode ``i`` is played with seed ``seed + i`` by every policy.
    * Each finished episode's record (``play_episode``) is appended to ``out_dir/episodes.jsonl``
      as one JSON line and flushed at once: an interrupted run loses no finished episode.
    * Resuming: calling again with the same arguments plays only the (policy, index) episodes not
      yet in ``episodes.jsonl`` (a last line cut short is dropped).  ``out_dir/run.json`` records
      the run (suite size and checksum, policy names, seed, env kwargs); a call describing a
      different run raises ValueError before anything is played or written.  A call that differs
      only in its policies plays the same episodes: the directory adds the new policies to
      ``run.json`` and keeps every record; the summary is of the policies asked for.
    * ``workers`` > 1: episodes run in that many "spawn" worker processes (capped at the cores
      available, ``available_cores``, and at the episodes left), each building one env
      (``ShadowHandoverEnv(**env_kwargs)``) and its policies once; the results are the same as
      with ``workers=1``, which runs in this process.
    * One run at a time per ``out_dir``: a second ``evaluate`` into a directory another run is
      playing into raises RunDirectoryInUse (an OSError) naming the holder, before it writes.
    * ``backend`` ``"ray"`` (``eval.backends``): the episodes run as Ray actors' tasks, ``workers``
      actors (None: one per CPU of the cluster) on the cluster at ``address`` (None: a local Ray
      instance started for the run); the records and the summary are the local backend's.  An
      ``address`` that accepts no connection (``check_ray_address``) raises ValueError within
      seconds, before anything is written.
    * ``policy_factory(name)`` builds a policy (default ``eval.policies.make_policy``); it must be
      picklable (a module-level function) when ``workers`` > 1, and the policy's ``name`` must be
      the name asked for.  ``env_kwargs`` must be JSON-able (it goes into ``run.json``).
    * ``summary.json`` (``summarize_by_policy``) and ``summary.md`` (``summary_markdown``) are written when all
      episodes are done; the summary is returned.  ``progress``: a tqdm bar counting episodes.
    * ``play`` ``"replay"``: each episode is recorded once and every policy scored on it, only its
      release played (``ReplayRunner``); the records are the full play's (``"full"``) but
      for ``wall_s``.  A task is then an episode (all its policies), not a (policy, episode).
    """
    if play not in PLAYS:
        raise ValueError(f"play must be one of {PLAYS}, got {play!r}")
    if ORACLE in policy_names and play != "replay":
        raise ValueError(f"policy {ORACLE!r} reads the release labels: it needs play='replay' (not --full-play)")
    scenarios, policy_names, out_dir = list(scenarios), list(policy_names), Path(out_dir)
    env_kwargs = {} if env_kwargs is None else env_kwargs
    if not scenarios:
        raise ValueError("the suite holds no scenario")
    if not policy_names or len(set(policy_names)) != len(policy_names):
        raise ValueError(f"policy_names must be non-empty and without repeats, got {policy_names}")
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if workers is None and backend == "local":
        workers = 1
    if backend == "ray":
        check_ray_address(address)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ValueError(f"workers must be an integer >= 1 (or None on Ray), got {workers!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:  # numpy seeds are >= 0
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    from eval.policies import policy_files

    files = {name: policy_files(name) for name in policy_names} if policy_factory is None else {}
    try:
        run = json.loads(json.dumps(_run_description(scenarios, policy_names, seed, env_kwargs, files)))
    except TypeError as err:
        raise ValueError(f"env_kwargs must be JSON-able (it is recorded in {RUN_FILE}): {err}") from None
    check_policies([n for n in policy_names if n != ORACLE], scenarios[0], seed, policy_factory, env_kwargs)

    out_dir.mkdir(parents=True, exist_ok=True)
    with run_lock(out_dir):
        return _evaluate_locked(scenarios, policy_names, out_dir, workers, seed, policy_factory, env_kwargs,
                                progress, run, backend, address, play)


def _evaluate_locked(scenarios, policy_names, out_dir, workers, seed, policy_factory, env_kwargs, progress,
                     run, backend, address, play="full") -> dict:
    """``evaluate`` once its arguments are checked and ``out_dir``'s lock is held."""
    run_path, episodes_path = out_dir / RUN_FILE, out_dir / EPISODES_FILE
    if run_path.exists():
        try:
            recorded = json.loads(run_path.read_text())
        except ValueError as err:
            raise ValueError(f"{run_path} is not readable JSON ({err}); use another directory") from None
        changed = sorted(k for k in run.keys() | (recorded.keys() if isinstance(recorded, dict) else set())
                         if not isinstance(recorded, dict) or recorded.get(k) != run.get(k))
        # an older run.json has no policy_files: its policies' files are taken as they are now
        recorded_files = (recorded.get("policy_files") or {}) if isinstance(recorded, dict) else {}
        if set(changed) - {"policies", "policy_files"}:
            raise ValueError(f"{out_dir} holds a different run (differs in {changed}); use another directory")
        _check_policy_files(out_dir, recorded_files, run["policy_files"])
        if changed:  # the same episodes for other policies: the run directory takes them in
            run = {**run, "policies": recorded["policies"] + [p for p in run["policies"] if p not in recorded["policies"]],
                   "policy_files": {**run["policy_files"], **recorded_files}}
            write_atomically(run_path, (json.dumps(run, indent=2) + "\n").encode())
    elif episodes_path.exists():
        raise ValueError(f"{episodes_path} exists without {RUN_FILE}: cannot tell which run it belongs to")
    else:
        write_atomically(run_path, (json.dumps(run, indent=2) + "\n").encode())

    finished = _read_finished(episodes_path, run, [json.loads(json.dumps(s.to_dict())) for s in scenarios])
    tasks = [(name, index, scenario, seed + index) for index, scenario in enumerate(scenarios)
             for name in policy_names if (name, index) not in finished]
    total = len(scenarios) * len(policy_names)
    with episodes_path.open("a") as log, tqdm(total=total, initial=total - len(tasks), unit="episode",
                                              disable=not progress) as bar:
        def record(episode: dict) -> None:
            log.write(json.dumps(episode) + "\n")
            log.flush()
            finished[(episode["policy"], episode["index"])] = episode
            bar.update()

        runner_args = (env_kwargs, policy_factory, policy_names)
        runner = _EpisodeRunner
        if play == "replay":  # one task per episode, returning the records of its policies
            by_episode: dict[int, list[str]] = {}
            for name, index, _, _ in tasks:
                by_episode.setdefault(index, []).append(name)
            tasks = [(names, index, scenarios[index], seed + index) for index, names in by_episode.items()]
            runner, record_one = ReplayRunner, record

            def record(episodes: list[dict]) -> None:
                for episode in episodes:
                    record_one(episode)
        if backend == "ray":
            run_ray(tasks, record, runner, runner_args, workers=workers, address=address)
        else:
            run_local(tasks, record, runner, runner_args, workers=worker_processes(workers, len(tasks)))

    records = [finished[(name, index)] for name in policy_names for index in range(len(scenarios))]
    summary = summarize_by_policy(records, policy_names)
    write_atomically(out_dir / SUMMARY_FILE, (json.dumps(summary, indent=2) + "\n").encode())
    write_atomically(out_dir / SUMMARY_MD_FILE, summary_markdown(summary).encode())
    return summary
