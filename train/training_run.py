"""Train a learned release policy: ``handover train --algo ppo --seed 0 --steps N --out runs/ppo-0``.

Reads the algorithm's hyperparameters from ``train/configs/<algo>.yml`` (``train.config``, which
checks the whole file first; rl-zoo3's format: the env
id as key; ``policy``, ``n_envs``, ``n_timesteps``, ``env_wrapper``, ``env_kwargs``, ``frame_stack``
and ``policy_kwargs`` as rl-zoo3 reads them, every other key an argument of the SB3 algorithm), and
this script's own settings from the file's ``handover_train`` entry (rl-zoo3 ignores it).  Trains on
``n_envs`` envs of ``train.ENV_ID`` on the batched vector env (``handover_gym.vector``: each of
``n_workers`` processes steps a block of envs per message) and writes into ``--out``:

==================  =============================================================================
file                content
==================  =============================================================================
checkpoints/        ``model_<steps>_steps.zip`` every ``checkpoint_freq`` steps (DQN: its replay
                    buffer beside it); a run restarted with the same ``--out`` resumes from the last
                    complete one (``train.checkpoints``: written whole, a kill never cuts one)
evaluations.jsonl   one line per validation evaluation (``train.selection``): steps, success rate,
                    statuses, wall time; the learning curve and the resume's eval history
best.zip            the checkpoint of the best validation success so far (model selection)
sb3-logs/           SB3's logger as CSV (losses, exploration rate, episode returns): from-<steps>/
                    progress.csv, one folder per training session (a resumed run starts another),
                    and TensorBoard's event files beside it when ``tensorboard`` is installed
run.lock            held while a run trains into ``--out`` (``handover_gym.run_files``): a second
                    run is refused naming the holder (run.lock.holder)
final.zip           the model at the end of training
train.json          the config, the seed, the steps, wall time, training env steps/s (learner
                    included, evaluations not), the share of that time spent collecting rollouts
==================  =============================================================================

## The hard parts, and what this script does about them

* **The release is irreversible and the reward comes once.**  The env's reward is zero until the
  outcome (``RewardSpec``); after a release every action is ignored.  ``env_wrapper:
  train.wrappers.CollapseAfterRelease`` (training only) plays the steps after a release inside the
  release step, so the outcome's reward lands on the decision that caused it.  The episode's return
  is unchanged; evaluation always plays the unchanged env through the harness.
* **Exploration.**  A policy releasing with p = ½ per 10 ms step lets go in the first few samples
  and never meets a pull, which comes hundreds of steps into an episode.  ``release_prior``
  sets the initial probability of releasing per step: PPO's and RecurrentPPO's release logit bias is
  set to logit(p) (their action head starts with near-zero weights, so p holds in every state), and
  DQN's epsilon-greedy exploration releases with p = ε/2 per step, so its ``exploration_*_eps`` are
  chosen small and its release Q-value bias starts ``release_q_offset`` below the hold's, so that
  the greedy policy starts by holding.  The prior trades survival for trying: an untrained policy
  survives n steps with P = (1 - p)^n, and entropy (PPO) or ε (DQN) keeps it trying (the values
  tried and what they did: docs/policies.md, "The first runs, on v1").  A constant per-step hazard
  puts nearly every exploratory release in the first 1/p steps; DQN's ``exploration: release-time``
  (``train.exploration``, off-policy, so the behaviour may differ from the greedy policy) instead
  draws one release step per episode uniformly over the first ``release_time_max_step`` steps, so
  every phase of a pull is tried about equally often.
* **Model selection on validation only**: every ``eval_freq`` steps the deterministic policy plays
  the first ``eval_episodes`` scenarios of the ``validation`` suite (``train.selection``, which
  refuses any other suite); the best is kept as ``best.zip``.  The episodes are played on
  ``eval_workers`` processes (``train.selection.ValidationPool``, started once per run; default one
  per core, 1 plays them in this process): the same statuses, episode by episode, as in this
  process, on the cores the training env's workers leave idle while the evaluation runs.
* **The RL set-up** (the configs; docs/policies.md, "The RL set-up"): gamma = 1 (episodes always end); ``normalize``: a frozen
  standardising extractor shipped in the zip (``train.normalize``); ``env_wrapper`` ends with
  ``train.shaping.PotentialShaping`` (potential-based shaping from ``info["receiver_can_carry"]``,
  optimum unchanged); ``asymmetric_critic`` (PPO): the critic also reads privileged state, the actor
  the observation only (``train.critic``); DQN's release-time draws over the whole episode with
  8-step returns; the decision threshold is chosen afterwards on validation (``train.decision``);
  ``train.driver`` runs the seeds x algorithms budget, the report and the ablation.
* **Training on recordings** (``handover_train.replay_dataset``, the configs in
  ``train/configs/replay/``): until a policy releases, its episode is the never-release rollout,
  so a recorded training set (``handover record --episodes N --no-snapshots``: observations and
  exact labels) is the whole training problem.  The env is ``train.replay_vec_env.ReplaySB3VecEnv``
  (one numpy program, no physics, the episode ends at the release with its exact outcome, so no
  ``CollapseAfterRelease``); the shaping's potential is the exact label (``replay_shaping: exact``:
  what a release now earns, latency included); the asymmetric critic's columns come from the
  recording; the normalisation from the training set's first episodes.  Every evaluation is the
  *decided* score on the recorded ``validation`` suite (``train.replay_selection``: the threshold
  chosen there from the labels, no physics), and the best one's checkpoint is kept as ``best.zip``
  with its decision file.  ``train.json`` adds the training set's size and recording cost.
* **Resumable**: restarted with the same ``--out``, a run loads the last checkpoint (and DQN's replay
  buffer), its step count and its evaluation history (best score, next evaluation step), and
  trains the remaining steps.  The RNG streams are not restored, so a resumed run is not bit-for-bit
  the uninterrupted one.

What the runs found (success per algorithm and seed, the exploration settings tried, the cost):
docs/policies.md ("The first runs, on v1"; "The RL set-up") and docs/performance.md ("Earlier
figures on v1").
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import pickle
import time
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from handover_gym.run_files import file_sha256, run_lock, write_atomically
from train import ENV_ID
from train.agent_policy import OFF_POLICY, SB3_ALGOS, AgentPolicy, algo_class
from train.checkpoints import buffer_path, latest_checkpoint, save_checkpoint, save_model
from train.decision import write_decision
from train.config import CONFIG_DIR, CONFIG_FILES, TRAIN_SECTION, ZOO_KEYS, eval_workers, load_config  # noqa: F401
from train.runlog import append_entry, read_log
from train.selection import ValidationPool, evaluate_on_validation

LOG_FILE, BEST_FILE, FINAL_FILE, INFO_FILE, LOGS = ("evaluations.jsonl", "best.zip", "final.zip", "train.json", "sb3-logs")
DATASETS_FILE = "datasets.json"  # a run on recordings: the sha256 of every recording it reads, from its first session


def env_wrappers(hyperparams: dict, settings: dict) -> list[str]:
    """The training env's wrappers, innermost first: the config's ``env_wrapper`` (one dotted path
    or a list, as rl-zoo3 reads it), then ``train.critic.PrivilegedObservation`` for an asymmetric critic."""
    wrappers = hyperparams.get("env_wrapper") or []
    wrappers = [wrappers] if isinstance(wrappers, str) else list(wrappers)
    return wrappers + (["train.critic.PrivilegedObservation"] if settings.get("asymmetric_critic") else [])


def make_vec_env_for(hyperparams: dict, seed: int, n_workers: int | None = None, wrappers: list[str] | None = None):
    """``n_envs`` envs, wrapped in ``wrappers`` (default: the config's), on ``n_workers`` processes of the batched vector env
    (``handover_gym.vector``: each worker steps a block of envs per message; default one worker
    per core, at most ``n_envs``; the config's ``handover_train.n_workers``), seeded ``seed + i``, with SB3's episode statistics."""
    from train.vec_env import BatchedSB3VecEnv

    n_envs = int(hyperparams.get("n_envs", 1))
    vec = BatchedSB3VecEnv(ENV_ID, n_envs, num_workers=n_workers,
                           env_kwargs=hyperparams.get("env_kwargs") or {},
                           wrapper_paths=env_wrappers(hyperparams, {}) if wrappers is None else wrappers)
    return with_episode_statistics(vec, hyperparams, seed)


def with_episode_statistics(vec, hyperparams: dict, seed: int):
    """``vec`` seeded ``seed``, with SB3's episode statistics (``VecMonitor``) and the config's frame stack."""
    from stable_baselines3.common.vec_env import VecFrameStack, VecMonitor

    vec.seed(seed)
    vec = VecMonitor(vec)
    if hyperparams.get("frame_stack"):
        vec = VecFrameStack(vec, int(hyperparams["frame_stack"]))
    return vec


def replay_training_set(settings: dict, env_kwargs: dict):
    """The training set of a run on recordings (``handover_train.replay_dataset``: one file or a
    list, their episodes in order, the first ``replay_episodes`` of them); a missing file, or one
    recorded with other physics than the config's ``env_kwargs``, is a ValueError naming it."""
    from handover_gym import replay
    from handover_gym.replay import recording_file

    files = training_files(settings)
    physics = replay.physics_kwargs(env_kwargs)
    episodes = []
    for file in files:
        if not Path(file).is_file():
            raise ValueError(f"handover_train.replay_dataset: no recording at {file} (make it with handover record "
                             f"--episodes N --seed S --no-snapshots --out {file})")
        dataset = recording_file.load(file)
        if dataset.env_kwargs != physics:
            raise ValueError(f"handover_train.replay_dataset: {file} was recorded with {dataset.env_kwargs}, the "
                             f"config's physics are {physics}")
        episodes += dataset.episodes
    limit = settings["replay_episodes"]
    if limit is not None and limit > len(episodes):
        raise ValueError(f"handover_train.replay_episodes: {limit} asked, the recordings hold {len(episodes)}")
    return replay.Dataset(physics, dataset.stride, episodes[:limit])


def training_files(settings: dict) -> list[str]:
    """The training set's recordings (``handover_train.replay_dataset``: one path or a list), in order."""
    files = settings["replay_dataset"]
    return [files] if isinstance(files, str) else list(files)


def recordings_read(settings: dict) -> dict[str, str]:
    """``{role: sha256}`` of the recordings a run on recordings reads (``training[i]``, ``validation``
    or, a list of selection recordings, ``validation[i]``)."""
    hashes = {f"training[{i}]": file_sha256(file) for i, file in enumerate(training_files(settings))}
    selection = settings["validation_dataset"]
    if isinstance(selection, list):
        hashes.update({f"validation[{i}]": file_sha256(file) for i, file in enumerate(selection)})
    else:
        hashes["validation"] = file_sha256(selection)
    return hashes


def check_same_recordings(out: Path, hashes: dict[str, str], resuming: bool) -> None:
    """A run's first session writes ``DATASETS_FILE``; a resume must read the same recordings, byte
    for byte (else ValueError naming the one that differs: the run would go on on other data)."""
    path = out / DATASETS_FILE
    if path.is_file():
        try:
            stored = json.loads(path.read_text())
        except ValueError:
            raise ValueError(f"{path}: not JSON; the run's recordings cannot be checked (use a new --out)") from None
        if stored != hashes:
            changed = sorted(k for k in set(stored) | set(hashes) if stored.get(k) != hashes.get(k))
            raise ValueError(f"{out}: resumed on other recordings than it was trained on ({', '.join(changed)}: sha256 "
                             f"{[stored.get(k, 'none')[:12] for k in changed]} then, {[hashes.get(k, 'none')[:12] for k in changed]} "
                             "now); resume with the same files or train in a new --out")
    elif resuming:
        raise ValueError(f"{out}: a run on recordings without {DATASETS_FILE}: its recordings cannot be checked "
                         "(train in a new --out)")
    else:
        write_atomically(path, (json.dumps(hashes, indent=1, sort_keys=True) + "\n").encode())


def make_replay_vec_env(hyperparams: dict, settings: dict, seed: int, dataset):
    """``n_envs`` envs over the recorded training set (``train.replay_vec_env``: the shaping of
    ``replay_shaping``, the critic's privileged columns with ``asymmetric_critic``), seeded
    ``seed``, with SB3's episode statistics and the config's frame stack."""
    from handover_gym.observations import DEFAULT_WINDOW
    from train.replay_vec_env import ReplaySB3VecEnv

    env_kwargs = hyperparams.get("env_kwargs") or {}
    vec = ReplaySB3VecEnv(dataset, int(hyperparams.get("n_envs", 1)), env_kwargs.get("observation", "features"),
                          env_kwargs.get("window", DEFAULT_WINDOW), seed, shaping=settings["replay_shaping"],
                          privileged=settings["asymmetric_critic"])
    return with_episode_statistics(vec, hyperparams, seed)


def set_release_prior(model, algo: str, settings: dict) -> None:
    """Start the policy cautious (module docstring, Exploration): p(release) per step = release_prior."""
    import torch

    p = float(settings["release_prior"])  # in (0, 0.5): train.config.CHECKS
    with torch.no_grad():
        if algo == "dqn":
            for net in (model.policy.q_net, model.policy.q_net_target):
                head = net.q_net[-1]
                head.bias[1] = head.bias[0] - float(settings["release_q_offset"])
        elif algo == "qr-dqn":  # the head's outputs are (quantile, action) pairs, action last
            for net in (model.policy.quantile_net, model.policy.quantile_net_target):
                bias = net.quantile_net[-1].bias.view(-1, 2)
                bias[:, 1] = bias[:, 0] - float(settings["release_q_offset"])
        else:
            head = model.policy.action_net
            head.bias[0], head.bias[1] = 0.0, float(np.log(p / (1.0 - p)))


def model_class(algo: str, settings: dict):
    """The algorithm's SB3 class; DQN (QR-DQN) with ``exploration: release-time`` is ``ReleaseTimeDQN`` (``ReleaseTimeQRDQN``)."""
    if settings["exploration"] == "release-time":
        from train.exploration import ReleaseTimeDQN, ReleaseTimeQRDQN

        return ReleaseTimeQRDQN if algo == "qr-dqn" else ReleaseTimeDQN
    return algo_class(algo)


def build_model(algo: str, hyperparams: dict, settings: dict, env, seed: int, training_set=None):
    """A new model; normalised by the statistics of the first ``normalize_episodes`` never-release
    rollouts: of the recorded ``training_set`` when given, else played anew."""
    kwargs = {k: v for k, v in hyperparams.items() if k not in ZOO_KEYS}
    if settings["exploration"] == "release-time":
        kwargs["release_time_max_step"] = settings["release_time_max_step"]
    policy, policy_kwargs = hyperparams.get("policy", "MlpPolicy"), dict(hyperparams.get("policy_kwargs") or {})
    if settings["normalize"] or settings["asymmetric_critic"]:
        from train.normalize import Standardize, observation_statistics, recorded_statistics

        frames = int(hyperparams.get("frame_stack") or 1)
        if training_set is None:
            mean, std = observation_statistics(frames, settings["normalize_episodes"])
        else:
            env_kwargs = hyperparams.get("env_kwargs") or {}
            mean, std = recorded_statistics(training_set.episodes[:settings["normalize_episodes"]], frames,
                                            env_kwargs.get("observation", "features"), env_kwargs.get("window", 5))
        if not settings["normalize"]:  # the asymmetric critic's extractor alone: it passes the observation as it is
            mean, std = [0.0] * len(mean), [1.0] * len(std)
        policy_kwargs["features_extractor_kwargs"] = {"mean": mean, "std": std}
        policy_kwargs["features_extractor_class"] = Standardize
    if settings["asymmetric_critic"]:
        from train.critic import AsymmetricActorCriticPolicy, AsymmetricExtractor

        policy, policy_kwargs["features_extractor_class"] = AsymmetricActorCriticPolicy, AsymmetricExtractor
    model = model_class(algo, settings)(policy, env, seed=seed, device="cpu", verbose=0,
                                        policy_kwargs=policy_kwargs or None, **kwargs)
    set_release_prior(model, algo, settings)
    return model


def load_checkpoint(algo: str, settings: dict, checkpoint: Path, env):
    """The run's model from ``checkpoint`` on ``env`` (and DQN's replay buffer beside it); a
    checkpoint that does not fit the config's env, or a buffer that cannot be read, is a ValueError
    naming the file."""
    try:
        model = model_class(algo, settings).load(checkpoint, env=env, device="cpu")
    except ValueError as err:  # SB3: the observation or action space differs from the env's
        raise ValueError(f"{checkpoint}: does not fit this run's config ({err})") from None
    if algo in OFF_POLICY:
        try:
            model.load_replay_buffer(buffer_path(checkpoint))
        except (EOFError, pickle.UnpicklingError, ValueError) as err:
            raise ValueError(f"{buffer_path(checkpoint)}: not a readable replay buffer ({err}); delete the "
                             "checkpoint's two files to resume from scratch") from None
    return model


def log_formats() -> list[str]:
    """SB3's logger outputs: CSV, and TensorBoard's event files beside it when ``tensorboard`` is
    installed (the ``train`` extra; SB3 users expect them)."""
    return ["csv", "tensorboard"] if importlib.util.find_spec("tensorboard") is not None else ["csv"]


def rollout_timer():
    """An SB3 callback whose ``rollout_s`` sums the wall time spent collecting rollouts (env
    stepping and the policy's forward pass)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class RolloutTimer(BaseCallback):
        def __init__(self):
            super().__init__()
            self.rollout_s, self._started = 0.0, None

        def _on_rollout_start(self) -> None:
            self._started = time.perf_counter()

        def _on_rollout_end(self) -> None:
            self.rollout_s += time.perf_counter() - self._started

        def _on_step(self) -> bool:
            return True

    return RolloutTimer()


def _callbacks(algo: str, settings: dict, out: Path, env_kwargs: dict, pool: ValidationPool | None,
               selection=None):
    from stable_baselines3.common.callbacks import BaseCallback

    class ValidationCallback(BaseCallback):
        """Every ``eval_freq`` env steps: the deterministic policy on the validation slice (on
        ``pool``'s processes, or in this process when it is None), or, training on recordings,
        the decided policy (``selection``: ``train.replay_selection.DecidedSelection``, its
        threshold chosen there, written beside ``best.zip`` as its decision file); the best by the
        declared objective (``handover_gym.objective``) kept as ``best.zip``; each result appended
        to ``evaluations.jsonl``."""

        def __init__(self):
            super().__init__()
            history = read_log(out / LOG_FILE)
            self.best = max((e["objective"] for e in history), default=None)  # None: nothing kept yet
            self.next_eval = (history[-1]["timesteps"] if history else 0) + settings["eval_freq"]
            self.eval_s = self.eval_in_rollouts_s = 0.0

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next_eval:
                started = time.perf_counter()
                self.evaluate()
                self.eval_in_rollouts_s += time.perf_counter() - started  # callbacks run inside rollouts
                self.next_eval += settings["eval_freq"]
            return True

        def evaluate(self) -> None:
            started = time.perf_counter()
            if selection is not None:
                result = selection.evaluate(self.model)
            elif pool is None:
                policy = AgentPolicy(self.model, algo)
                result = evaluate_on_validation(policy.reset, policy.act, settings["eval_episodes"], env_kwargs)
            else:
                result = pool.evaluate(self.model)
            self.eval_s += time.perf_counter() - started
            entry = {"timesteps": int(self.num_timesteps), **result, "wall_s": time.time()}
            if self.best is None or result["objective"] > self.best:
                self.best = result["objective"]
                save_model(self.model, out / BEST_FILE)
                if selection is not None:
                    write_decision(algo, out / BEST_FILE, file_sha256(out / BEST_FILE), result["episodes"],
                                   {float(t): score for t, score in result["candidates"].items()},
                                   result["selection_s"], selection="labels", observation=selection.observation_kwargs)
            append_entry(out / LOG_FILE, entry)

    class Checkpointer(BaseCallback):
        """Every ``checkpoint_freq`` env steps: ``save_checkpoint``."""

        def _on_training_start(self) -> None:
            every = settings["checkpoint_freq"]
            self.next_save = (self.num_timesteps // every + 1) * every

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next_save:
                save_checkpoint(self.model, algo, out)
                self.next_save = (self.num_timesteps // settings["checkpoint_freq"] + 1) * settings["checkpoint_freq"]
            return True

    return ValidationCallback(), rollout_timer(), Checkpointer()


def train_one_run(algo: str, seed: int, steps: int | None, out: Path | str, config: Path | None = None) -> dict:
    """Train (or resume) one run; returns what ``train.json`` holds."""
    import torch
    from stable_baselines3.common.logger import configure as configure_logger

    torch.set_num_threads(1)  # this process steps a block of envs between updates; the other cores step the others
    out = Path(out)
    hyperparams, settings = load_config(algo, config)
    steps = int(steps if steps is not None else float(hyperparams["n_timesteps"]))
    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps}")
    out.mkdir(parents=True, exist_ok=True)
    with ExitStack() as cleanup:  # the lock is released, the env's and the pool's processes end, however the run ends
        cleanup.enter_context(run_lock(out))  # one run at a time in out (handover_gym.run_files)
        checkpoint = latest_checkpoint(out, algo)  # a run of another algorithm fails here, before the env starts
        env_kwargs = hyperparams.get("env_kwargs") or {}
        training_set = selection = pool = None
        if settings["replay_dataset"] is not None:  # module docstring: Training on recordings
            from train.replay_selection import DecidedSelection

            training_set = replay_training_set(settings, env_kwargs)
            selection = DecidedSelection(algo, settings["validation_dataset"], settings["eval_episodes"], env_kwargs)
            recordings = recordings_read(settings)
            check_same_recordings(out, recordings, resuming=checkpoint is not None)
            env = make_replay_vec_env(hyperparams, settings, seed, training_set)
        else:
            env = make_vec_env_for(hyperparams, seed, settings["n_workers"], env_wrappers(hyperparams, settings))
        cleanup.callback(env.close)
        if checkpoint is None:
            model = build_model(algo, hyperparams, settings, env, seed, training_set)
        else:
            model = load_checkpoint(algo, settings, checkpoint, env)
        workers = eval_workers(settings)
        if training_set is None and workers > 1:
            pool = ValidationPool(algo, settings["eval_episodes"], env_kwargs, workers)
            cleanup.callback(pool.close)
        validation, timer, saver = _callbacks(algo, settings, out, env_kwargs, pool, selection)
        started_steps, started = model.num_timesteps, time.perf_counter()
        # SB3's own figures (losses, exploration rate, episode returns) in the run, one file per session
        model.set_logger(configure_logger(str(out / LOGS / f"from-{started_steps}"), log_formats()))
        if steps > model.num_timesteps:
            model.learn(total_timesteps=steps - model.num_timesteps, callback=[validation, timer, saver],
                        reset_num_timesteps=checkpoint is None)
        history = read_log(out / LOG_FILE)
        if not history or history[-1]["timesteps"] < model.num_timesteps:
            validation.evaluate()  # the last steps always get an evaluation
        wall_s = time.perf_counter() - started
        save_model(model, out / FINAL_FILE)
        save_checkpoint(model, algo, out)
        trained = model.num_timesteps - started_steps
        # this session's wall time in three parts: collecting rollouts (without the evaluations the
        # callbacks run inside them), the learner's updates, and the validation evaluations
        rollout_s = timer.rollout_s - validation.eval_in_rollouts_s
        learner_s = wall_s - rollout_s - validation.eval_s
        training_s = max(wall_s - validation.eval_s, 1e-9)
        info = {"algo": algo, "seed": seed, "env_id": ENV_ID, "steps": int(model.num_timesteps),
                "resumed_from": None if checkpoint is None else checkpoint.name, "hyperparams": hyperparams,
                "settings": settings, "wall_s_this_session": wall_s,
                "env_steps_per_s": trained / training_s, "rollout_fraction": rollout_s / training_s,
                "validation_eval_s": validation.eval_s, "best_objective": validation.best,
                "time_shares": {name: part / max(wall_s, 1e-9) for name, part in
                                (("rollouts", rollout_s), ("learner", learner_s), ("evaluation", validation.eval_s))}}
        if training_set is not None:  # what the recordings cost, once, outside this run's wall time
            recorded = training_set.episodes
            info["training_set"] = {
                "files": settings["replay_dataset"], "sha256": recordings, "episodes": len(recorded),
                "env_steps": int(sum(e.steps for e in recorded)),
                "record_cpu_s": float(sum(e.record_cpu_s for e in recorded)),
                "label_cpu_s": float(sum(e.labels.cpu_s for e in recorded))}
        write_atomically(out / INFO_FILE, (json.dumps(info, indent=2) + "\n").encode())
    return info


def parse_seeds(text: str) -> list[int]:
    try:
        seeds = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise ValueError(f"seeds must be comma-separated integers, got {text!r}") from None
    if not seeds or len(set(seeds)) != len(seeds) or min(seeds) < 0:  # numpy's seeds are >= 0
        raise ValueError(f"seeds must be non-empty integers >= 0 without repeats, got {text!r}")
    return seeds


def run(args: argparse.Namespace) -> dict:
    """``--seed S --out DIR`` trains one run in DIR; ``--seeds 0,1,2 --out DIR`` one per seed in
    DIR/seed-S: one after the other (``--backend local``), or as Ray tasks on a cluster
    (``--backend ray [--address ADDR]``, each task reserving ``n_workers`` CPUs: the processes
    of its vector env, the learner's among them)."""
    if not args.seeds:
        return train_one_run(args.algo, args.seed, args.steps, args.out, args.config)
    seeds = parse_seeds(args.seeds)
    runs = [(args.algo, s, args.steps, Path(args.out) / f"seed-{s}", args.config) for s in seeds]
    if getattr(args, "backend", "local") == "ray":
        return dict(zip((f"seed-{s}" for s in seeds), train_on_ray(runs, getattr(args, "address", None))))
    return {f"seed-{s}": train_one_run(*run_args) for s, run_args in zip(seeds, runs)}


def train_on_ray(runs: list[tuple], address: str | None = None) -> list[dict]:
    """``train_one_run(*run)`` for every run, as Ray tasks (a local Ray instance when ``address`` is None)."""
    from train.cluster import ray_session, training_cpus

    with ray_session(address) as ray:
        tasks = []
        for run_args in runs:  # (algo, seed, steps, out, config), as train_one_run() takes them
            _, settings = load_config(run_args[0], run_args[4])
            tasks.append(ray.remote(num_cpus=training_cpus(ray, settings["n_workers"]))(train_one_run).remote(*run_args))
        return ray.get(tasks)


def add_arguments(parser: argparse.ArgumentParser, algos: tuple[str, ...] = SB3_ALGOS) -> None:
    parser.add_argument("--algo", required=True, choices=algos)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--seeds", default=None, help="comma-separated seeds, one run each in OUT/seed-S")
    parser.add_argument("--steps", type=int, default=None, help="env steps (default: the config's n_timesteps)")
    parser.add_argument("--out", type=Path, required=True, help="run directory (resumed if it holds checkpoints)")
    parser.add_argument("--config", type=Path, default=None, help="YAML file (default: train/configs/<algo>.yml)")
    parser.add_argument("--backend", choices=("local", "ray"), default="local",
                        help="with --seeds: one after the other here (default) or as Ray tasks")
    parser.add_argument("--address", default=None, help="with --backend ray: a running cluster's address")


def main(argv: list[str] | None = None) -> int:
    """``python -m train.training_run``, the deprecated alias of ``handover train`` (which adds the classifier)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_arguments(parser)
    print(json.dumps(run(parser.parse_args(argv)), indent=2))
    return 0


if __name__ == "__main__":  # the command of the previous layout (python -m train.train too), for one release
    from handover_gym.moved_modules import warn_old_command

    warn_old_command("handover train")
    raise SystemExit(main())
