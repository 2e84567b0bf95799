"""Record each episode once, replay every release exactly (the stopping structure).

Until a policy releases, the hand holds and the world runs as under ``never``: the action is
{hold, release} and a release is final.  A policy's episode is therefore the never-release rollout
up to its release step ``k``, then that release's branch.  This module holds:

- ``RecordedEpisode``: one never-release rollout of ``ShadowHandoverEnv`` — the per-sample
  inputs of every observation mode (``forces``: ᴮf and ᴱf as the observation window holds them,
  float64; ``raw``: the tared BioTac counts over ``COUNT_SCALE``, float32, exactly the ``raw``
  observation's values), the ``info`` ground truth of every step, the never-release end, and
  ``snapshot.Snapshot``s every ``stride`` steps.
  ``observations(mode, window)`` rebuilds the observation sequence of any mode and window with
  the env's own ``ObservationBuilder``: equal to the env's, bit for bit.  Its snapshots are
  ``snapshot.to_bytes`` blobs (data only, ``state_codec``).
- ``play_release``: the episode of a policy that releases at step ``k`` (acts 1 on observation
  ``k``, observation 0 being reset's), played from the nearest snapshot at or before ``k``: the
  same steps, outcome and reward as a full play.
- ``label``: what a release at every step earns (status, latency, reward), from branches.  The
  status is piecewise constant in ``k``, so it is played on a grid (every ``LABEL_GRID`` steps,
  and around every change of the ground truth: the pull's onset, ``receiver_can_carry``, the events
  in progress) and each grid interval whose ends differ is bisected until its change point is
  between two adjacent played steps.  Latency and reward within a segment follow from the status
  and the release time, with the env's own arithmetic.  Where the outcome is a race rather than a
  function of the ground truth (a pull the receiver cannot yet carry: ``_uncarried_pull_steps``)
  every step is played.  Elsewhere a segment shorter than the grid that starts and ends inside
  one grid interval would be missed; ``handover replay-check --dense`` plays every step of every
  pull against the labels (docs/harness.md: no miss on the suites it was run on).
- ``Dataset``: recorded episodes with the env arguments that made them; its file (HDF5, data
  only, the world's fingerprint, checked on load) is ``recording_file``'s.

Which env arguments a recording fixes (``PHYSICS_KWARGS``): everything that changes what happens
(version, controller, force source, noise, patience, force limit, rewards, grasp bank, object,
sampler).  ``observation`` and ``window`` are not among them: a recording serves every mode.

**Stride.**  A snapshot every ``DEFAULT_STRIDE`` = 20 steps (0.2 s): a branch then replays on
average 9.5 hold steps before its release, against 20-100 steps after it (a handover is confirmed
0.2 s after the object leaves the fingers, a false release after the fall or 1 s), and a
snapshot (about 8 kB compressed) costs about 400 bytes per step.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from handover_gym.replay import snapshot
from handover_gym.env import ShadowHandoverEnv
from handover_gym.objective import TRUNCATED
from handover_gym.observations import (COUNT_SCALE, RAW_MODES, ObservationBuilder, change_lags, observation_shape,
                                       raw_changes)
from handover_gym.scenarios import Scenario

PHYSICS_KWARGS = ("object", "version", "controller", "force_source", "noise_scale", "sampler", "reward",
                  "patience_s", "force_limit_N", "grasp_bank_size")
DEFAULT_STRIDE = 20
LABEL_GRID = 25  # steps between played releases of the label search's first pass (0.25 s)


def physics_kwargs(env_kwargs: dict) -> dict:
    """The part of ``ShadowHandoverEnv`` arguments that a recording fixes (``PHYSICS_KWARGS``);
    another key but ``observation`` and ``window`` raises ValueError naming it."""
    allowed = PHYSICS_KWARGS + ("observation", "window")
    unknown = sorted(set(env_kwargs) - set(allowed))
    if unknown:
        raise ValueError(f"env_kwargs: unknown or not recordable key(s) {unknown}; allowed keys are {list(allowed)}")
    return {key: value for key, value in env_kwargs.items() if key in PHYSICS_KWARGS}


def recording_env(env_kwargs: dict | None = None) -> ShadowHandoverEnv:
    """The env that records and plays branches: ``env_kwargs``' physics, the ``raw`` observation
    with the BioTac (so that its window holds the raw counts; ``forces`` with the oracle) and the
    smallest window (only its newest row is read)."""
    kwargs = physics_kwargs(env_kwargs or {})
    mode = "raw" if kwargs.get("force_source", "biotac") == "biotac" else "forces"
    return ShadowHandoverEnv(**kwargs, observation=mode, window=2)


@dataclass
class Labels:
    """What a release at step ``k`` (0 <= k < steps) earns, as full plays give it."""

    status: np.ndarray  # (steps,) str: the outcome's status (or "truncated")
    latency_s: np.ndarray  # (steps,) float64: release time - pull onset for a handover, else NaN
    reward: np.ndarray  # (steps,) float64: the env's reward
    played: np.ndarray  # (steps,) bool: the steps whose release was played (the others inferred)
    wall_s: float  # the label search's wall time
    cpu_s: float  # and this process's CPU time

    @property
    def handover(self) -> np.ndarray:
        return self.status == "handover"


@dataclass
class RecordedEpisode:
    """One never-release rollout (module docstring).  Arrays have one row per observation: row 0
    is reset's, row k the observation after k env steps; ``steps`` env steps in all."""

    index: int  # the scenario's place in its suite
    seed: int
    scenario: dict
    sampled: bool  # the env drew the scenario at reset (reset with the seed only), else it was given
    forces: np.ndarray  # (steps + 1, 18) float64: ᴮf (9) then ᴱf (9) of each sample, N
    raw: np.ndarray | None  # (steps + 1, 3, 20) float32: tared PDC and electrodes / COUNT_SCALE
    time_s: np.ndarray  # (steps + 1,)
    pull_in_progress: np.ndarray  # (steps + 1,) bool
    receiver_can_carry: np.ndarray  # (steps + 1,) bool
    active_events: list[tuple[str, ...]]  # steps + 1 entries
    end_status: str  # the never-release outcome's status, or "truncated"
    end_reward: float
    end_outcome: dict | None  # info["outcome"] of the last step (None when truncated)
    truncation_reason: str | None
    snapshots: dict[int, bytes]  # step -> snapshot.to_bytes(Snapshot)
    record_wall_s: float
    record_cpu_s: float  # this process's CPU time of the recording (the wall time on a loaded machine is more)
    labels: Labels | None = None
    _observation_cache: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def steps(self) -> int:
        return len(self.time_s) - 1

    def reset_kwargs(self) -> dict:
        """``reset``'s arguments that start this episode again."""
        return {"seed": self.seed} if self.sampled else {"seed": self.seed, "options": {"scenario": self.scenario}}

    def snapshot_at_or_before(self, k: int) -> snapshot.Snapshot | None:
        """The latest snapshot at a step <= ``k`` (None: reset is the latest)."""
        steps = [s for s in self.snapshots if s <= k]
        if not steps:
            return None
        try:
            return snapshot.from_bytes(self.snapshots[max(steps)])
        except ValueError as err:  # state_codec.StateFormatError: a damaged snapshot in a file
            raise ValueError(f"episode {self.index}: snapshot at step {max(steps)}: {err}") from None

    def observations(self, mode: str = "features", window: int = 5, cache: bool = True) -> np.ndarray:
        """(steps + 1, *observation_shape) float32: what the env in ``mode`` with ``window``
        returns at reset and after each step (built by its ``ObservationBuilder``; cached unless
        ``cache`` is False: a pass over thousands of episodes of a window mode, read once)."""
        key = (mode, window)
        if key in self._observation_cache:
            return self._observation_cache[key]
        observations = self._build_observations(mode, window)
        if cache:
            self._observation_cache[key] = observations
        return observations

    def _build_observations(self, mode: str, window: int) -> np.ndarray:
        shape = observation_shape(mode, window)
        if mode in RAW_MODES and self.raw is None:
            raise ValueError(f"observation {mode!r} needs a recording made with the biotac force source")
        out = np.empty((self.steps + 1, *shape), np.float32)
        if mode in RAW_MODES:  # the window of the recorded per-sample values (the first repeated before it)
            padded = np.concatenate([np.repeat(self.raw[:1], window - 1, axis=0), self.raw])
            if mode == "raw_changes":  # each step's newest row and the rows each lag before it, all steps at once
                lagged = np.stack([padded[window - 1 - lag:len(padded) - lag] for lag in change_lags(window)], axis=1)
                return raw_changes(padded[window - 1:], lagged)
            for k in range(self.steps + 1):
                out[k] = padded[k:k + window]
            return out
        forces = self.forces.reshape(-1, 2, 3, 3)
        builder = ObservationBuilder(mode, window)
        builder.reset(forces[0, 0], forces[0, 1], None)
        out[0] = builder.observation()
        for k in range(1, self.steps + 1):
            builder.push(forces[k, 0], forces[k, 1], None)
            out[k] = builder.observation()
        return out

    def info(self, k: int) -> dict:
        """``info``'s ground truth of observation ``k`` (released False: the rollout never releases)."""
        return {"time_s": float(self.time_s[k]), "active_events": list(self.active_events[k]),
                "pull_in_progress": bool(self.pull_in_progress[k]),
                "receiver_can_carry": bool(self.receiver_can_carry[k]), "released": False}

    def oracle_step(self) -> int | None:
        """The earliest step whose release hands over (privileged: reads the labels)."""
        if self.labels is None:
            raise ValueError("oracle_step needs the episode's labels (record with labels)")
        steps = np.flatnonzero(self.labels.handover)
        return int(steps[0]) if len(steps) else None


def _raw_row(env: ShadowHandoverEnv) -> np.ndarray:
    return (env.observations.raw_window[-1] / COUNT_SCALE).astype(np.float32)


def record_episode(env: ShadowHandoverEnv, scenario: Scenario | None, seed: int, index: int = 0,
                   stride: int = DEFAULT_STRIDE) -> RecordedEpisode:
    """The never-release rollout of ``scenario`` with ``seed`` on ``env`` (a ``recording_env``),
    with a snapshot every ``stride`` steps; ``scenario`` None: the env draws it at reset from
    ``seed`` (as ``reset(seed=seed)`` does)."""
    if isinstance(stride, bool) or not isinstance(stride, int) or stride < 1:
        raise ValueError(f"stride must be an integer >= 1 step, got {stride!r}")
    started, started_cpu = time.perf_counter(), time.process_time()
    with_raw = env.observation_mode == "raw"
    _, info = env.reset(seed=seed, options=None if scenario is None else {"scenario": scenario})
    scenario_dict = info["scenario"]
    env.start_recording()
    forces, raw, infos, snapshots = [env.observations.forces_window[-1].copy()], [], [info], {}
    if with_raw:
        raw.append(_raw_row(env))
    step, reward, truncated = 0, 0.0, False
    try:
        while True:
            _, reward, terminated, truncated, info = env.step(0)
            step += 1
            forces.append(env.observations.forces_window[-1].copy())
            if with_raw:
                raw.append(_raw_row(env))
            infos.append(info)
            if terminated or truncated:
                break
            if step % stride == 0:
                snapshots[step] = snapshot.to_bytes(env.snapshot(step))
    finally:
        env.start_recording(False)
    outcome = info.get("outcome")
    return RecordedEpisode(
        index=index, seed=seed, scenario=scenario_dict, sampled=scenario is None, forces=np.array(forces),
        raw=np.array(raw) if with_raw else None, time_s=np.array([i["time_s"] for i in infos]),
        pull_in_progress=np.array([i["pull_in_progress"] for i in infos]),
        receiver_can_carry=np.array([i["receiver_can_carry"] for i in infos]),
        active_events=[tuple(i["active_events"]) for i in infos],
        end_status=TRUNCATED if truncated else outcome["status"], end_reward=float(reward), end_outcome=outcome,
        truncation_reason=info.get("truncation_reason"), snapshots=snapshots,
        record_wall_s=time.perf_counter() - started, record_cpu_s=time.process_time() - started_cpu)


@dataclass
class Branch:
    """A full play's end, had the policy released at ``release_step`` (None: never)."""

    release_step: int | None
    status: str
    reward: float
    outcome: dict | None  # info["outcome"] (None when truncated)
    truncation_reason: str | None
    steps: int  # env steps of the whole episode
    time_s: float  # the last step's time
    played_steps: int  # env steps this replay played (0 for the never-release end)

    @property
    def latency_s(self) -> float | None:
        """The handover's latency (s, release time less pull onset); None unless a handover."""
        return self.outcome["latency_s"] if self.status == "handover" else None


def play_to_end(env: ShadowHandoverEnv, release_step: int | None, step: int = 0) -> tuple[int, float, bool, dict]:
    """Step ``env`` (at step ``step`` of its episode) to the episode's end, releasing at step
    ``release_step`` (None: never) and holding at every other; returns the steps then played in all
    (``step`` included), the last step's reward, whether it was truncated, and its info."""
    while True:
        _, reward, terminated, truncated, info = env.step(1 if step == release_step else 0)
        step += 1
        if terminated or truncated:
            return step, reward, truncated, info


def play_release(env: ShadowHandoverEnv, episode: RecordedEpisode, k: int | None) -> Branch:
    """The end of the episode of a policy that releases at step ``k`` (None: never), played on
    ``env`` (a ``recording_env`` of the episode's arguments) from the nearest snapshot."""
    if k is None:
        return Branch(None, episode.end_status, episode.end_reward, episode.end_outcome, episode.truncation_reason,
                      episode.steps, float(episode.time_s[-1]), 0)
    if not 0 <= k < episode.steps:
        raise ValueError(f"release step must be in [0, {episode.steps}) for this episode, got {k}")
    env.reset(**episode.reset_kwargs())
    saved = episode.snapshot_at_or_before(k)
    step = 0
    if saved is not None:
        env.restore_snapshot(saved)
        step = saved.step
    start = step
    step, reward, truncated, info = play_to_end(env, k, step)
    outcome = info.get("outcome")
    return Branch(k, TRUNCATED if truncated else outcome["status"], float(reward), outcome,
                  info.get("truncation_reason"), step, float(info["time_s"]), step - start)


def _uncarried_pull_steps(episode: RecordedEpisode) -> set[int]:
    """Every release step ``k`` of the pull (observation ``k`` or ``k + 1`` in the pull) at which
    the receiver cannot carry the object (``receiver_can_carry`` False at ``k`` or ``k + 1``).

    There a release's outcome is a race, not a function of the ground truth: the grip's vertical
    hold is below the weight, so the released object slides in the person's grip, and it is a
    handover when the person has carried it alone for ``HANDOVER_CONFIRM_S`` before it has slid
    ``SLIP_OUT_M`` (a drop otherwise).  Who wins depends on how far the hold is below the weight
    (v2: ``(1 + margin) · max(rise · W, |lift + pull_z|)``, which rises with the lift and falls
    again as a tug of war's pull has a downward part) and on how the object leaves the opening
    fingers (the load share flickers as fingertips lose contact while the person draws the object
    out), so the status can change from one step to the next and back (measured: docs/harness.md,
    "Labels against full plays", why the status is not monotone in the pull).  Every such step is
    played."""
    pull, carry = episode.pull_in_progress, episode.receiver_can_carry
    race = (pull[:-1] | pull[1:]) & ~(carry[:-1] & carry[1:])
    return {int(k) for k in np.flatnonzero(race)}


def _truth_changes(episode: RecordedEpisode) -> set[int]:
    """The steps where a release's outcome may change: next to a change of the ground truth (pull
    onset, ``receiver_can_carry``, the events in progress), and every step of the pull at which
    the receiver cannot carry the object (``_uncarried_pull_steps``)."""
    changes = set()
    for series in (episode.pull_in_progress, episode.receiver_can_carry):
        changes.update(int(k) for k in np.flatnonzero(series[1:] != series[:-1]) + 1)
    changes.update(k for k in range(1, len(episode.active_events))
                   if episode.active_events[k] != episode.active_events[k - 1])
    return {j for k in changes for j in (k - 1, k, k + 1)} | _uncarried_pull_steps(episode)


def label(env: ShadowHandoverEnv, episode: RecordedEpisode, grid: int = LABEL_GRID) -> Labels:
    """The release labels of every step (module docstring), played on ``env`` (a
    ``recording_env`` of the episode's arguments); stored in ``episode.labels`` and returned.

    Played: every ``grid`` steps, the last step, and ``_truth_changes``: ±1 step around every
    change of the ground truth and every step of the pull at which the receiver cannot carry the
    object (where the status can change from one step to the next and back,
    ``_uncarried_pull_steps``); then each interval between played steps whose ends differ is
    bisected.  A step inside an interval whose played ends agree takes their status unplayed
    (``played`` False): exact as long as no segment starts and ends inside such an interval, which
    ``eval.bench.replay_check``'s dense mode measures (``docs/harness.md``)."""
    started, started_cpu = time.perf_counter(), time.process_time()
    n = episode.steps
    played: dict[int, Branch] = {}

    def status(k: int) -> str:
        if k not in played:
            played[k] = play_release(env, episode, k)
        return played[k].status

    def refine(a: int, b: int) -> None:  # the change points between a and b, both played
        if b - a <= 1 or status(a) == status(b):
            return
        m = (a + b) // 2
        status(m)
        refine(a, m)
        refine(m, b)

    points = sorted({k for k in _truth_changes(episode) if 0 <= k < n} | set(range(0, n, grid)) | {n - 1})
    for k in points:
        status(k)
    for a, b in zip(points, points[1:]):
        refine(a, b)
    known = sorted(played)
    statuses = np.empty(n, dtype=object)
    for a, b in zip(known, known[1:] + [n]):
        statuses[a:b] = played[a].status
    statuses = statuses.astype(str)
    latency, reward = release_outcomes(env, episode, statuses)
    mask = np.zeros(n, bool)
    mask[known] = True
    episode.labels = Labels(statuses, latency, reward, mask, time.perf_counter() - started,
                            time.process_time() - started_cpu)
    return episode.labels


def release_outcomes(env: ShadowHandoverEnv, episode: RecordedEpisode, statuses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The latency (s; NaN but for a handover) and reward a release at each step earns, given the
    status it ends with at each step (``statuses``, str, one per step from 0): a handover's latency
    is the tracker's, release time less pull onset; the reward the env's (``env.reward_of``, 0 for
    a truncated branch).  ``label`` labels with it, and ``recording_file`` checks stored labels."""
    handover = statuses == "handover"
    latency = np.full(len(statuses), np.nan)
    if handover.any():
        latency[handover] = episode.time_s[:len(statuses)][handover] - Scenario.from_dict(episode.scenario).pull.start
    kinds, inverse = np.unique(statuses, return_inverse=True)
    reward = np.array([0.0 if s == TRUNCATED else np.nan if s == "handover" else env.reward_of(s, None)
                       for s in kinds])[inverse.ravel()]
    reward[handover] = [env.reward_of("handover", float(s)) for s in latency[handover]]
    return latency, reward


@dataclass
class Dataset:
    """Recorded episodes of one set of env arguments (``physics_kwargs``); ``recording_file.save``
    and ``recording_file.load`` write and read its file."""

    env_kwargs: dict
    stride: int
    episodes: list[RecordedEpisode]


def _without_cache(episode: RecordedEpisode) -> RecordedEpisode:
    copy = RecordedEpisode(**{k: v for k, v in vars(episode).items() if k != "_observation_cache"})
    return copy


EPISODES_PER_TASK = 4  # a worker's task: a few episodes, so that long and short ones balance out


class Recorder:
    """A recording worker's runner (``record`` with workers): its recording env; plays a task
    ``[(index, scenario, seed)]`` into its recorded (and labelled) episodes."""

    def __init__(self, kwargs: dict, stride: int, with_labels: bool, keep_snapshots: bool):
        self.env, self.stride = recording_env(kwargs), stride
        self.with_labels, self.keep_snapshots = with_labels, keep_snapshots

    def __call__(self, task: list[tuple[int, Scenario | None, int]]) -> list[RecordedEpisode]:
        episodes = []
        for index, scenario, seed in task:
            episode = record_episode(self.env, scenario, seed, index, self.stride)
            if self.with_labels:
                label(self.env, episode)
            if not self.keep_snapshots:
                episode.snapshots = {}
            episodes.append(_without_cache(episode))
        return episodes

    def close(self) -> None:
        self.env.close()


def record(scenarios: list[Scenario | None], seeds: list[int], env_kwargs: dict | None = None,
           stride: int = DEFAULT_STRIDE, with_labels: bool = True, indices: list[int] | None = None,
           workers: int = 1, keep_snapshots: bool = True, progress=None) -> Dataset:
    """Record (and label, unless ``with_labels`` is False) each scenario with its seed (a
    scenario None: drawn by the env at reset, ``record_episode``), in this process or on
    ``workers`` processes (``worker_pool.WorkerPool``: the same episodes, each depends only on its
    scenario and seed).  ``keep_snapshots`` False drops the snapshots once the labels are found:
    a training set needs only the observations and labels, at about a third of the size.
    ``progress(done, total)`` is called as episodes finish."""
    if len(scenarios) != len(seeds):
        raise ValueError(f"one seed per scenario: {len(scenarios)} scenarios, {len(seeds)} seeds")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    kwargs = physics_kwargs(env_kwargs or {})
    items = [(k if indices is None else indices[k], scenario, seed) for k, (scenario, seed) in enumerate(zip(scenarios, seeds))]
    tasks = [items[k:k + EPISODES_PER_TASK] for k in range(0, len(items), EPISODES_PER_TASK)]
    done: dict[int, list[RecordedEpisode]] = {}

    def finished(task: int, episodes: list[RecordedEpisode]) -> None:
        done[task] = episodes
        if progress is not None:
            progress(sum(len(e) for e in done.values()), len(items))

    if workers == 1:
        recorder = Recorder(kwargs, stride, with_labels, keep_snapshots)
        try:
            for task, items_of_task in enumerate(tasks):
                finished(task, recorder(items_of_task))
        finally:
            recorder.close()
    else:
        from handover_gym.worker_pool import WorkerPool

        pool = WorkerPool(Recorder, (kwargs, stride, with_labels, keep_snapshots), min(workers, len(tasks)),
                          what="recording pool")
        try:
            pool.map(tasks, finished)
        finally:
            pool.close()
    return Dataset(kwargs, stride, [e for task in range(len(tasks)) for e in done[task]])
