"""A training config (``train/configs/<algo>.yml``, rl-zoo3's format) read and checked whole before
anything runs, and the ``train`` command's options checked against what the algorithm uses.

The file maps ``train.ENV_ID`` to the env's entry -- rl-zoo3's keys (``ZOO_KEYS``) and the SB3
algorithm's own arguments -- and ``handover_train`` to this project's settings (``TRAIN_DEFAULTS``).
Every value is checked here, so that a bad file fails in one line naming the file, the key and what
it may be (``ValueError``), never as a traceback from SB3, torch or YAML minutes into a run:

* the file: readable YAML whose top level is a mapping of ``ENV_ID``, ``handover_train`` and other
  registered env ids (their entries are not read);
* the env's entry: ``policy`` one of the algorithm's policy names (SB3's ``policy_aliases``);
  ``n_envs`` an integer >= 1; ``n_timesteps`` a number >= 1 (rl-zoo3 requires it); ``frame_stack``
  an integer >= 0; ``env_wrapper`` an importable dotted name or a non-empty list of them (innermost first); ``env_kwargs`` a mapping of
  ``ShadowHandoverEnv``'s arguments; ``policy_kwargs`` a mapping; every other key an argument of the
  algorithm's class, of the type of its default there (a bool for a bool, an integer for an integer,
  a number for a float; ``learning_rate`` > 0 and ``gamma`` in (0, 1]);
* ``handover_train``: a mapping of ``TRAIN_DEFAULTS``' keys (``CHECKS`` says what each may be).
"""

from __future__ import annotations

import argparse
import inspect
import numbers
from pathlib import Path

import gymnasium
import yaml

from handover_gym.env import ShadowHandoverEnv
from handover_gym.vector import available_cores
from train import ENV_ID
from train.agent_policy import SB3_ALGOS, algo_class
from train.episodes import validation_scenarios

CONFIG_DIR = Path(__file__).resolve().parent / "configs"
# QR-DQN is trained on recordings only: its only config is the replay one
CONFIG_FILES = {"ppo": "ppo.yml", "dqn": "dqn.yml", "qr-dqn": "replay/qrdqn.yml", "recurrent-ppo": "recurrent_ppo.yml"}
TRAIN_SECTION = "handover_train"
# rl-zoo3 keys this script applies itself; every other key of the env's entry goes to the algorithm
ZOO_KEYS = ("policy", "n_envs", "n_timesteps", "env_wrapper", "env_kwargs", "frame_stack", "policy_kwargs")
# arguments of the algorithm that train.build_model sets itself (a config must not)
SET_BY_TRAIN = ("self", "policy", "env", "seed", "device", "verbose", "policy_kwargs", "tensorboard_log",
                "_init_setup_model")
TRAIN_DEFAULTS = {
    "release_prior": 0.005,  # train.training_run's docstring's trade-off; the PPO config sets 0.02
    "release_q_offset": 1.0,  # DQN: one reward unit, the gap between a good and a bad outcome
    "eval_freq": 10_000,  # env steps between validation evaluations (~25 episodes of training)
    "eval_episodes": 40,  # validation scenarios per evaluation (~15 s on one core)
    "checkpoint_freq": 10_000,
    "n_workers": None,  # processes of the batched vector env (None: one per core, at most n_envs)
    "eval_workers": None,  # processes playing the validation evaluations (None: one per core; 1: in this process)
    "exploration": "epsilon",  # DQN: SB3's epsilon-greedy, or "release-time" (train.exploration)
    "release_time_max_step": 800,  # DQN with release-time exploration: T ~ U[0, this) steps
    "normalize": False,  # standardise the observation by frozen statistics shipped in the agent (train.normalize)
    "normalize_episodes": 20,  # never-release rollouts the statistics are computed from (train.normalize.STAT_EPISODES)
    "asymmetric_critic": False,  # PPO: the critic also sees privileged state, the actor does not (train.critic)
    # training on recordings (train.training_run, "Training on recordings"): the training set's
    # files (handover record --episodes N --no-snapshots), the recorded validation suite (handover
    # record --suite validation), the shaping's potential (train.replay_vec_env.SHAPINGS), and how
    # many of the training set's episodes to use (None: all; the dataset-size ablation)
    "replay_dataset": None,
    "validation_dataset": None,
    "replay_shaping": "exact",
    "replay_episodes": None,
}
EXPLORATIONS = ("epsilon", "release-time")
SHAPINGS = ("exact", "receiver-can-carry", "none")  # train.replay_vec_env's (not imported: it needs SB3's VecEnv)


def _is_int(value) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _is_number(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _positive_int(value) -> bool:
    return _is_int(value) and value >= 1


def _positive_int_or_null(value) -> bool:
    return value is None or _positive_int(value)


# handover_train's keys: (is the value allowed, what it may be)
CHECKS = {
    "release_prior": (lambda v: _is_number(v) and 0.0 < v < 0.5, "a number in (0, 0.5)"),
    "release_q_offset": (_is_number, "a number"),
    "eval_freq": (_positive_int, "an integer >= 1 (env steps)"),
    "eval_episodes": (_positive_int, "an integer >= 1 (validation episodes)"),
    "checkpoint_freq": (_positive_int, "an integer >= 1 (env steps)"),
    "n_workers": (_positive_int_or_null, "an integer >= 1 or null (one per core)"),
    "eval_workers": (_positive_int_or_null, "an integer >= 1 or null (one per core)"),
    "exploration": (lambda v: v in EXPLORATIONS, f"one of {EXPLORATIONS}"),
    "release_time_max_step": (_positive_int, "an integer >= 1 (env steps)"),
    "normalize": (lambda v: isinstance(v, bool), "true or false"),
    "normalize_episodes": (_positive_int, "an integer >= 1 (never-release rollouts)"),
    "asymmetric_critic": (lambda v: isinstance(v, bool), "true or false"),
    "replay_dataset": (lambda v: v is None or (isinstance(v, str) and v) or
                       (isinstance(v, list) and v and all(isinstance(f, str) and f for f in v)),
                       "null, a recording's path or a non-empty list of them"),
    "validation_dataset": (lambda v: v is None or (isinstance(v, str) and v) or (
        isinstance(v, list) and v and all(isinstance(p, str) and p for p in v)),
        "null, a recording's path or a list of them (validation, validation-gentle)"),
    "replay_shaping": (lambda v: v in SHAPINGS, f"one of {SHAPINGS}"),
    "replay_episodes": (_positive_int_or_null, "an integer >= 1 or null (all)"),
}


def _read_yaml(path: Path):
    try:
        return yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ValueError(f"config: no file {path}") from None
    except yaml.YAMLError as err:
        raise ValueError(f"{path}: not valid YAML ({' '.join(str(err).split())})") from None


def _mapping(value, where: str, allowed: str) -> dict:
    if not isinstance(value, dict):
        raise ValueError(f"{where} must be a mapping of {allowed}, got {value!r}")
    return value


def _check_settings(section: dict, where: str) -> dict:
    unknown = sorted(set(section) - set(TRAIN_DEFAULTS))
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; allowed keys are {list(TRAIN_DEFAULTS)}")
    settings = {**TRAIN_DEFAULTS, **section}
    for key, (allowed, what) in CHECKS.items():
        if not allowed(settings[key]):
            raise ValueError(f"{where}.{key} must be {what}, got {settings[key]!r}")
    try:
        validation_scenarios(episodes=settings["eval_episodes"])
    except ValueError as err:
        raise ValueError(f"{where}.eval_episodes: {err}") from None
    return settings


def _algorithm_arguments(algo: str) -> dict[str, object]:
    """The algorithm's arguments a config may set, with their defaults."""
    parameters = inspect.signature(algo_class(algo).__init__).parameters
    return {name: p.default for name, p in parameters.items() if name not in SET_BY_TRAIN}


def _check_argument(key: str, value, default, where: str) -> None:
    """A value of the type of the algorithm's default (module docstring)."""
    if isinstance(default, bool):
        ok, what = isinstance(value, bool), "true or false"
    elif isinstance(default, numbers.Integral):
        ok, what = _is_int(value) or (key == "train_freq" and isinstance(value, list)), "an integer"
    elif isinstance(default, numbers.Real):
        ok, what = _is_number(value), "a number"
    else:
        ok, what = True, ""
    if key == "learning_rate":
        ok, what = ok and value > 0, "a number > 0"
    elif key == "gamma":
        ok, what = ok and 0 < value <= 1, "a number in (0, 1]"
    if not ok:
        raise ValueError(f"{where}.{key} must be {what}, got {value!r}")


def _check_wrapper(dotted, where: str) -> None:
    what = "an importable dotted name (e.g. train.wrappers.CollapseAfterRelease)"
    if not isinstance(dotted, str) or "." not in dotted:
        raise ValueError(f"{where}.env_wrapper must be {what}, got {dotted!r}")
    module, _, name = dotted.rpartition(".")
    try:
        wrapper = getattr(__import__(module, fromlist=[name]), name)
    except (ImportError, AttributeError):
        raise ValueError(f"{where}.env_wrapper must be {what}: cannot import {dotted!r}") from None
    if not callable(wrapper):
        raise ValueError(f"{where}.env_wrapper must be {what}: {dotted!r} is not callable")


def _check_hyperparams(algo: str, entry: dict, where: str) -> dict:
    arguments = _algorithm_arguments(algo)
    unknown = sorted(set(entry) - set(ZOO_KEYS) - set(arguments))
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; allowed keys are {list(ZOO_KEYS) + list(arguments)}")
    policies = tuple(algo_class(algo).policy_aliases)
    if entry.get("policy", "MlpPolicy") not in policies:
        raise ValueError(f"{where}.policy must be one of {policies}, got {entry['policy']!r}")
    if "n_timesteps" not in entry:
        raise ValueError(f"{where}: n_timesteps is missing (the run's env steps, a number >= 1)")
    if not (_is_number(entry["n_timesteps"]) and entry["n_timesteps"] >= 1):
        raise ValueError(f"{where}.n_timesteps must be a number >= 1, got {entry['n_timesteps']!r}")
    if not _positive_int(entry.get("n_envs", 1)):
        raise ValueError(f"{where}.n_envs must be an integer >= 1, got {entry['n_envs']!r}")
    frames = entry.get("frame_stack")
    if not (frames is None or (_is_int(frames) and frames >= 0)):
        raise ValueError(f"{where}.frame_stack must be an integer >= 0 or null, got {frames!r}")
    observation = (entry.get("env_kwargs") or {}).get("observation", "features")
    if frames is not None and frames > 1 and observation != "features":
        # VecFrameStack interleaves a window's frames along its last axis, which the shipped agent's
        # own stack (train.agent_policy) does not rebuild: a window mode is its own history
        raise ValueError(f"{where}.frame_stack must be 0, 1 or null with observation {observation!r} (its "
                         f"window is its history; frames stack only the features vector), got {frames!r}")
    wrappers = entry.get("env_wrapper")
    for dotted in ([] if wrappers is None else [wrappers] if isinstance(wrappers, str) else
                   wrappers if isinstance(wrappers, list) and wrappers else [wrappers]):
        _check_wrapper(dotted, where)
    env_arguments = [a for a in inspect.signature(ShadowHandoverEnv.__init__).parameters if a != "self"]
    env_kwargs = _mapping(entry.get("env_kwargs") or {}, f"{where}.env_kwargs", f"ShadowHandoverEnv's arguments {env_arguments}")
    if sorted(set(env_kwargs) - set(env_arguments)):
        raise ValueError(f"{where}.env_kwargs: unknown key(s) {sorted(set(env_kwargs) - set(env_arguments))}; "
                         f"allowed keys are {env_arguments}")
    _mapping(entry.get("policy_kwargs") or {}, f"{where}.policy_kwargs", "the policy's arguments")
    for key, value in entry.items():
        if key in arguments:
            _check_argument(key, value, arguments[key], where)
    return dict(entry)


def load_config(algo: str, path: Path | None = None) -> tuple[dict, dict]:
    """(the env's hyperparameters, this script's settings) of an algorithm's YAML file, checked
    (module docstring); any fault is a ValueError naming the file and the key."""
    if algo not in SB3_ALGOS:
        raise ValueError(f"algo must be one of {SB3_ALGOS}, got {algo!r}")
    path = Path(path) if path is not None else CONFIG_DIR / CONFIG_FILES[algo]
    data = _mapping(_read_yaml(path), str(path), f"{ENV_ID!r} and {TRAIN_SECTION!r}")
    # rl-zoo3 files may hold entries of other envs (v1's, kept for reproduction): only ENV_ID's is read
    unknown = sorted(key for key in set(data) - {ENV_ID, TRAIN_SECTION} if key not in gymnasium.registry)
    if unknown:
        raise ValueError(f"{path}: unknown key(s) {unknown}; allowed keys are {[ENV_ID, TRAIN_SECTION]} "
                         "and other registered env ids")
    if ENV_ID not in data:
        raise ValueError(f"{path}: no entry for {ENV_ID!r} (keys: {sorted(data)})")
    entry = _mapping(data[ENV_ID], f"{path}: {ENV_ID}", "rl-zoo3's keys and the algorithm's arguments")
    section = _mapping(data.get(TRAIN_SECTION, {}), f"{path}: {TRAIN_SECTION}", f"{list(TRAIN_DEFAULTS)}")
    settings = _check_settings(section, f"{path}: {TRAIN_SECTION}")
    if settings["exploration"] != "epsilon" and algo not in ("dqn", "qr-dqn"):
        raise ValueError(f"{path}: {TRAIN_SECTION}.exploration {settings['exploration']!r} is for dqn and qr-dqn only, "
                         f"got algo {algo!r}")
    if settings["replay_dataset"] is not None:
        if settings["validation_dataset"] is None:
            raise ValueError(f"{path}: {TRAIN_SECTION}.validation_dataset must be a recording of the validation "
                             "suite (handover record --suite validation) when replay_dataset is given")
        if entry.get("env_wrapper"):
            raise ValueError(f"{path}: {ENV_ID}.env_wrapper must be absent with {TRAIN_SECTION}.replay_dataset: a "
                             "replayed episode ends at its release and is shaped by replay_shaping")
    if settings["asymmetric_critic"] and algo != "ppo":
        raise ValueError(f"{path}: {TRAIN_SECTION}.asymmetric_critic is for ppo only, got algo {algo!r}")
    return _check_hyperparams(algo, entry, f"{path}: {ENV_ID}"), settings


def eval_workers(settings: dict) -> int:
    """The validation evaluations' processes: ``eval_workers``, None meaning one per core."""
    return available_cores() if settings["eval_workers"] is None else settings["eval_workers"]


def check_options(args: argparse.Namespace) -> None:
    """Refuse the ``train`` command's options that would be ignored: with ``--algo classifier``
    (``train.classifier.train_classifier`` takes ``--out`` and ``--seed``) every other one;
    ``--backend ray`` without ``--seeds``; ``--address`` without ``--backend ray``."""
    if args.algo == "classifier":
        given = [option for option, value in (("--seeds", args.seeds), ("--steps", args.steps),
                                              ("--config", args.config), ("--address", args.address))
                 if value is not None] + (["--backend ray"] if args.backend == "ray" else [])
        if given:
            raise ValueError(f"--algo classifier takes only --out and --seed; it does not use {', '.join(given)}")
        return
    if args.backend == "ray" and not args.seeds:
        raise ValueError("--backend ray runs the seeds of --seeds as Ray tasks; give --seeds (or drop --backend)")
    if args.address is not None and args.backend != "ray":
        raise ValueError("--address is the Ray cluster of --backend ray; give --backend ray (or drop --address)")
