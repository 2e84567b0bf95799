"""Trained agents as release policies (``handover_gym.policy.ReleasePolicy``).

``AgentPolicy`` wraps a Stable-Baselines3 model loaded from its zip without any env: at
``reset`` it clears the recurrent state (RecurrentPPO's LSTM) and the frame stack; ``act`` feeds
the observation alone (stacked as ``VecFrameStack`` stacks it during training, when the model was
trained on stacked frames) to the model.  Every agent computes what ``model.predict(...,
deterministic=True)`` computes -- the argmax of the action logits (PPO's and RecurrentPPO's mode
of their categorical) or of the Q-values -- with its actor's weights evaluated by
``train.batch_invariant``, whose result for an observation does not depend on the batch it is in:
``actions_over`` scores a whole recorded episode of PPO, DQN or QR-DQN in one pass with ``act``'s
decisions bit for bit (the harness's replay, ``eval.harness.release_step``; selection on recordings,
``train.replay_selection``), and RecurrentPPO's LSTM is stepped in the same arithmetic.

Names: ``ppo``, ``dqn``, ``recurrent-ppo`` and ``classifier`` load the shipped files in
``train/agents/`` (package data); ``ppo:PATH``, ``dqn:PATH``, ``recurrent-ppo:PATH`` and
``classifier:PATH`` load a file of a run (``runs/ppo-0/best.zip``, ``runs/classifier/classifier.pt``).
An SB3 agent with a decision file beside its zip (``best.decision.json``, ``train.decision``) plays
the threshold chosen there on validation; without one, the argmax.
"""

from __future__ import annotations

import importlib.resources
import json
import math
import warnings
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from handover_gym.observations import (DEFAULT_OBSERVATION, FEATURES_DIM, MAX_WINDOW, MIN_CHANGES_WINDOW,
                                       check_observation_spec, observation_shape)
from handover_gym.run_files import file_sha256
from train.batch_invariant import Network, group_means, lstm_of, network_of
from train.classifier import stacked_frames

AGENTS = ("ppo", "dqn", "qr-dqn", "recurrent-ppo", "classifier")
SB3_ALGOS = ("ppo", "dqn", "qr-dqn", "recurrent-ppo")
OFF_POLICY = ("dqn", "qr-dqn")  # a replay buffer beside each checkpoint; a Q-value head
ACTION_SPACE = gym.spaces.Discrete(2)  # ShadowHandoverEnv: 0 hold, 1 release


def algo_class(algo: str):
    """The SB3 class of an algorithm name."""
    if algo == "ppo":
        from stable_baselines3 import PPO

        return PPO
    if algo == "dqn":
        from stable_baselines3 import DQN

        return DQN
    if algo == "qr-dqn":
        from sb3_contrib import QRDQN

        return QRDQN
    if algo == "recurrent-ppo":
        from sb3_contrib import RecurrentPPO

        return RecurrentPPO
    raise ValueError(f"algo must be one of {SB3_ALGOS}, got {algo!r}")


def shipped_path(name: str) -> Path:
    """The shipped file of an agent name (``train/agents/<name>.zip``, the classifier's ``.pt``)."""
    suffix = ".pt" if name == "classifier" else ".zip"
    return Path(str(importlib.resources.files("train") / "agents" / f"{name}{suffix}"))


class AgentPolicy:
    """A trained SB3 model as a ``ReleasePolicy``; ``name`` is the name it was asked for.

    ``threshold`` None plays the argmax (SB3's deterministic action); a number plays the decision
    rule ``train.decision`` chose on validation: release when ``release_score`` -- pi(release) for
    PPO and RecurrentPPO, Q(release) - Q(hold) for DQN and QR-DQN -- exceeds it.

    PPO, DQN and QR-DQN act on the (stacked) observation alone: their actor is evaluated by
    ``train.batch_invariant`` (its weights as they are when the policy is made), one observation at
    a time in ``act`` and a whole episode's observations at once in ``actions_over`` and
    ``release_scores``, with the same bits (``batchable`` True).  RecurrentPPO's actor
    (``RecurrentActor``, the same arithmetic with its LSTM) is stepped one observation at a time
    (``batchable`` False: its score depends on its state)."""

    def __init__(self, model, name: str, threshold: float | None = None, observation_kwargs: dict | None = None):
        self.model, self.name, self.threshold = model, name, threshold
        # what it sees, as trained: {"observation": mode, "window": samples} (its decision file's), which
        # the harness plays it on; None: the env's own (an agent without a decision file)
        self.observation_kwargs = observation_kwargs
        policy = model.policy
        # the actor's input: an asymmetric critic's extra (privileged) columns are never fed (train.critic)
        extractor = getattr(policy, "features_extractor", None)
        width = getattr(extractor, "observation_dim", None) or model.observation_space.shape[-1]
        self.asymmetric = hasattr(policy, "action_logits")
        # VecFrameStack concatenates frames along the last axis, oldest first
        self.frames = width // FEATURES_DIM if len(model.observation_space.shape) == 1 else 1
        self.input_shape = (width,) if self.asymmetric else model.observation_space.shape
        self.recurrent = hasattr(policy, "lstm_actor")
        self.value_based = hasattr(policy, "q_net") or hasattr(policy, "quantile_net")
        self.batchable = not self.recurrent
        self.actor = RecurrentActor(policy) if self.recurrent else actor_network(policy, self.asymmetric)
        policy.set_training_mode(False)
        self.reset()

    def reset(self) -> None:
        self.state = None  # RecurrentPPO's (hidden, cell), (1, hidden) each; None: zeros, an episode's start
        self.stack = np.zeros(self.input_shape, dtype=np.float32)

    def _input(self, observation: np.ndarray) -> np.ndarray:
        """The observation as the model takes it (stacked as ``VecFrameStack`` stacked it in training)."""
        observation = np.asarray(observation, dtype=np.float32)
        if self.frames > 1:
            width = observation.shape[-1]
            self.stack = np.roll(self.stack, -width, axis=-1)
            self.stack[..., -width:] = observation
            observation = self.stack
        return observation

    def act(self, observation: np.ndarray) -> int:
        return int(self._actions(self._action_values(observation))[0])

    def release_score(self, observation: np.ndarray) -> float:
        """pi(release | observation) (PPO, RecurrentPPO) or Q(release) - Q(hold) (DQN, QR-DQN);
        advances the frame stack and the recurrent state as ``act`` does."""
        return float(self.release_scores_of(self._action_values(observation))[0])

    def _action_values(self, observation: np.ndarray) -> np.ndarray:
        """The (1, 2) action values of one observation (advancing the frame stack, and the LSTM's state)."""
        x = self._input(observation)[None]
        if not self.recurrent:
            return self.actor(x)
        logits, hidden, cell = self.actor.step(x, *(self.state or self.actor.initial_state(1)))
        self.state = (hidden, cell)
        return logits

    def release_scores(self, observations: np.ndarray) -> np.ndarray:
        """``release_score`` of every observation of an episode's sequence (rows, from its first
        observation on, frames stacked with zeros before it as after ``reset``), in one batched pass:
        the bits ``release_score`` gives one at a time.  Not for RecurrentPPO (ValueError)."""
        return self.release_scores_of(self.actor(self._sequence_inputs(observations)))

    def actions_over(self, observations: np.ndarray) -> np.ndarray:
        """``act``'s action (0 hold, 1 release) at every observation of an episode's sequence (as
        ``release_scores``), in one batched pass.  Not for RecurrentPPO (ValueError)."""
        return self._actions(self.actor(self._sequence_inputs(observations)))

    def _sequence_inputs(self, observations: np.ndarray) -> np.ndarray:
        if self.recurrent:
            raise ValueError(f"{self.name}: a recurrent policy's scores depend on its state: score it step by step")
        observations = np.asarray(observations, dtype=np.float32)
        return stacked_frames(observations, self.frames) if self.frames > 1 else observations

    def release_scores_of(self, values: np.ndarray) -> np.ndarray:
        """The release scores of rows of action values (Q-values; PPO's logits: pi(release) = 1 / (1 + e^(l_hold - l_release)))."""
        if self.value_based:
            return values[:, 1] - values[:, 0]
        return 1.0 / (1.0 + np.exp(values[:, 0] - values[:, 1]))

    def _actions(self, values: np.ndarray) -> np.ndarray:
        """The actions of rows of action values: the decision rule (score > threshold), else the
        argmax (release only when its value is the higher: a tie holds, as argmax takes the first)."""
        if self.threshold is not None:
            return (self.release_scores_of(values) > self.threshold).astype(np.int64)
        return (values[:, 1] > values[:, 0]).astype(np.int64)


class RecurrentActor:
    """RecurrentPPO's actor in ``train.batch_invariant``'s arithmetic: the features extractor
    (``Standardize`` or flatten), the actor's LSTM (``Lstm``), the policy net and the action net,
    one step of any number of rows (episodes in lockstep) at a time: a row's logits are the same bits
    alone or among others.  (SB3's own torch modules, in float32, give pi(release) within about
    1e-7 of these.)"""

    def __init__(self, policy):
        self.features = extractor_then(policy.pi_features_extractor)
        self.lstm = lstm_of(policy.lstm_actor)
        self.head = network_of(policy.mlp_extractor.policy_net, policy.action_net)

    def initial_state(self, rows: int) -> tuple[np.ndarray, np.ndarray]:
        """The (hidden, cell) states of ``rows`` episodes at their start (zeros, as SB3 resets them)."""
        return np.zeros((rows, self.lstm.hidden)), np.zeros((rows, self.lstm.hidden))

    def step(self, x: np.ndarray, hidden: np.ndarray, cell: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(logits (rows, 2), hidden, cell) after observations ``x`` (rows, inputs)."""
        hidden, cell = self.lstm.step(self.features(x), hidden, cell)
        return self.head(hidden), hidden, cell


def actor_network(policy, asymmetric: bool) -> Network | QuantileMeans:
    """The batch-invariant ``Network`` of a non-recurrent SB3 policy's action values: DQN's Q-values,
    QR-DQN's quantiles (``QuantileMeans`` takes their means), PPO's logits (through an asymmetric
    critic's standardisation of the observation alone, ``train.critic``); the features extractor
    a ``train.normalize.Standardize`` or SB3's ``FlattenExtractor`` (any other: ValueError)."""
    if hasattr(policy, "q_net"):
        extractor, body = policy.q_net.features_extractor, [policy.q_net.q_net]
    elif hasattr(policy, "quantile_net"):
        extractor, body = policy.quantile_net.features_extractor, [policy.quantile_net.quantile_net]
    else:
        extractor = policy.features_extractor.standardize if asymmetric else policy.pi_features_extractor
        body = [policy.mlp_extractor.policy_net, policy.action_net]
    network = extractor_then(extractor, *body)
    return QuantileMeans(network, policy.quantile_net.n_quantiles) if hasattr(policy, "quantile_net") else network


def extractor_then(extractor, *body) -> Network:
    """The ``Network`` of a features extractor (``train.normalize.Standardize``: its mean and std;
    SB3's flatten) followed by the torch modules ``body``."""
    from train.normalize import Standardize

    if isinstance(extractor, Standardize):
        return network_of(*body, standardize=(extractor.mean.numpy(), extractor.std.numpy()))
    return network_of(extractor, *body)


class QuantileMeans:
    """QR-DQN's Q-values: the mean over its quantiles of each action's outputs (``group_means``)."""

    def __init__(self, quantiles: Network, n_quantiles: int):
        self.quantiles, self.n_quantiles = quantiles, n_quantiles

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return group_means(self.quantiles(x), self.n_quantiles)


def decision_path(agent: Path | str) -> Path:
    """The decision file beside an agent's zip (``train.decision`` writes it)."""
    return Path(agent).with_suffix(".decision.json")


def read_decision(agent: Path | str, algo: str) -> dict | None:
    """The decision file of the ``algo`` agent at ``agent`` (None without one), checked: a JSON
    object whose ``threshold`` is a finite number, whose ``algo`` is ``algo``, and whose
    ``model_sha256`` (when there is one: older files have none) is the zip's;
    anything else is a ValueError naming the file."""
    path = decision_path(agent)
    if not path.exists():
        return None
    try:
        decision = json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError) as err:
        raise ValueError(f"{path}: not a decision file (not JSON: {err}); choose it again "
                         "(handover decide, or handover campaign decide)") from None
    threshold = decision.get("threshold") if isinstance(decision, dict) else None
    if isinstance(threshold, bool) or not isinstance(threshold, (int, float)) or not math.isfinite(threshold):
        raise ValueError(f"{path}: not a decision file (threshold must be a finite number, got {threshold!r})")
    if decision.get("algo") != algo:
        raise ValueError(f"{path}: a decision of a {decision.get('algo')!r} agent, the zip beside it is {algo!r}")
    try:
        check_observation_spec(decision.get("observation", DEFAULT_OBSERVATION))
    except ValueError as err:
        raise ValueError(f"{path}: not a decision file ({err})") from None
    recorded = decision.get("model_sha256")
    if recorded is not None and recorded != file_sha256(agent):
        raise ValueError(f"{path}: chosen for another model than {Path(agent).name} (its sha256 differs); "
                         "choose it again (handover campaign decide)")
    return decision


def algo_of_policy(policy_class) -> str | None:
    """The algorithm name whose SB3 class uses ``policy_class`` (SB3's ``policy_aliases``; a subclass
    of one, such as ``train.critic.AsymmetricActorCriticPolicy``, counts as its algorithm's), or None."""
    if not isinstance(policy_class, type):
        return None
    exact = [algo for algo in SB3_ALGOS if policy_class in algo_class(algo).policy_aliases.values()]
    return next(iter(exact), None) or next(
        (algo for algo in SB3_ALGOS if any(issubclass(policy_class, c) for c in algo_class(algo).policy_aliases.values())),
        None)


def checked_model_data(algo: str, path: Path | str) -> dict:
    """The saved attributes (the zip's ``data``) of an SB3 model file, checked to be a model of
    ``algo`` with the env's action space (hold / release); any fault is a ValueError naming the file."""
    from stable_baselines3.common.save_util import json_to_data

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{algo}: no trained agent at {path}")
    try:
        with zipfile.ZipFile(path) as archive:
            data = json_to_data(archive.read("data").decode())
    except (zipfile.BadZipFile, KeyError, ValueError, UnicodeDecodeError) as err:
        raise ValueError(f"{path}: not a Stable-Baselines3 model file ({err})") from None
    found = algo_of_policy(data.get("policy_class"))
    if found != algo:
        raise ValueError(f"{path}: a {found or 'non-SB3'} model, not {algo} (load it as "
                         f"{found + ':PATH' if found else 'one of ' + str(SB3_ALGOS)})")
    if data.get("action_space") != ACTION_SPACE:
        raise ValueError(f"{path}: action space {data.get('action_space')}, the env's is {ACTION_SPACE}")
    return data


# SB3 (>= 2.7) builds DQN's n-step buffer itself when ``n_steps`` > 1: it sets
# ``replay_buffer_class = NStepReplayBuffer`` with ``replay_buffer_kwargs`` {n_steps, gamma}, and saves
# both.  Loading such a file, it then sees a replay_buffer_class that was "passed" and warns that
# ``n_steps`` is ignored -- yet the saved kwargs still carry n_steps, so the loaded buffer does use
# n-step returns.  ``save_exclusions`` keeps the class SB3 chose out of new files (on loading, SB3
# chooses it again, silently); ``load_model`` silences the false warning for files written before.
_FALSE_NSTEP_WARNING = r"`n_steps=\d+` is ignored because a custom `replay_buffer_class` \(`NStepReplayBuffer`\)"


def save_exclusions(model) -> list[str]:
    """The attributes ``model.save(..., exclude=...)`` leaves out (see above): the replay buffer's
    class when SB3 chose it itself (DQN with n-step returns)."""
    from stable_baselines3.common.buffers import NStepReplayBuffer

    chosen = getattr(model, "replay_buffer_class", None) is NStepReplayBuffer
    return ["replay_buffer_class"] if chosen and model.replay_buffer_kwargs.get("n_steps") == model.n_steps else []


def _nstep_buffer_saved(data: dict) -> bool:
    """Whether a model file's data sets up n-step returns through the saved buffer kwargs (the false warning's case)."""
    kwargs = data.get("replay_buffer_kwargs")
    return isinstance(kwargs, dict) and data.get("n_steps", 1) > 1 and kwargs.get("n_steps") == data.get("n_steps")


def load_model(algo: str, path: Path | str):
    """An SB3 model from its file, without an env: ``checked_model_data``, and an observation space
    that ``AgentPolicy`` can feed -- the ``features`` observation (FEATURES_DIM,) or a stack of
    frames of it (k x FEATURES_DIM,), or a window mode's (``forces`` (w, 18), ``raw`` (w, 3, 20),
    ``raw_changes`` (6, 3, 20)),
    as the harness's env gives it (the agent's decision file names which)."""
    from train.critic import PRIVILEGED_KEYS, AsymmetricActorCriticPolicy

    data = checked_model_data(algo, path)
    shape = getattr(data.get("observation_space"), "shape", None)
    # an asymmetric critic's frames carry the privileged columns too (train.critic), which the actor never reads
    asymmetric = isinstance(data.get("policy_class"), type) and issubclass(data["policy_class"], AsymmetricActorCriticPolicy)
    frame = FEATURES_DIM + (len(PRIVILEGED_KEYS) if asymmetric else 0)
    window_mode = shape is not None and len(shape) > 1 and (
        (2 <= shape[0] <= MAX_WINDOW and any(tuple(shape) == observation_shape(mode, shape[0]) for mode in ("forces", "raw")))
        or tuple(shape) == observation_shape("raw_changes", MIN_CHANGES_WINDOW))
    if not window_mode and (shape is None or len(shape) != 1 or shape[0] % frame):
        raise ValueError(f"{path}: observation shape {shape}, not the env's features observation "
                         f"({frame},), a stack of k of it (k x {frame},) or a window mode's (w x 18, w x 3 x 20, 6 x 3 x 20)")
    try:
        with warnings.catch_warnings():
            if _nstep_buffer_saved(data):
                warnings.filterwarnings("ignore", message=_FALSE_NSTEP_WARNING, category=UserWarning)
            return algo_class(algo).load(path, device="cpu")
    except (zipfile.BadZipFile, RuntimeError, EOFError, KeyError) as err:
        raise ValueError(f"{path}: cannot load the {algo} model ({err})") from None


def agent_files(name: str) -> dict[str, dict | None]:
    """The files that make agent ``name`` (``AGENT`` or ``AGENT:PATH``) play what it plays: its
    ``model`` (zip, or the classifier's ``.pt``) and its ``decision`` (the decision file, or the
    classifier's ``.json`` with its threshold), each ``{"path", "sha256"}``, or None where there is
    no such file: a run records them, so that a resume with other files is refused."""
    base, sep, path = name.partition(":")
    if base not in AGENTS or (sep and not path):
        raise ValueError(f"agent must be one of {AGENTS}, optionally AGENT:PATH, got {name!r}")
    model = Path(path) if sep else shipped_path(base)
    decision = model.with_suffix(".json") if base == "classifier" else decision_path(model)
    return {role: {"path": str(file.resolve()), "sha256": file_sha256(file)} if file.is_file() else None
            for role, file in (("model", model), ("decision", decision))}


def make_agent(name: str):
    """A learned release policy by name: ``AGENT`` (shipped) or ``AGENT:PATH``.

    Sets torch to one intra-op thread: a policy acts on one observation at a time, and more
    threads only contend with the env (and the harness's other workers) for the cores (measured:
    docs/performance.md, "Costs quoted in the code, measured")."""
    torch.set_num_threads(1)
    base, sep, path = name.partition(":")
    if base not in AGENTS or (sep and not path):
        raise ValueError(f"agent must be one of {AGENTS}, optionally AGENT:PATH, got {name!r}")
    file = Path(path) if sep else shipped_path(base)
    if base == "classifier":
        from train.classifier import ClassifierPolicy

        policy = ClassifierPolicy.load(file)
    else:
        model = load_model(base, file)  # a zip of another algorithm is refused naming the zip, before its decision
        decision = read_decision(file, base)
        policy = AgentPolicy(model, name, None if decision is None else float(decision["threshold"]),
                             None if decision is None else decision.get("observation", DEFAULT_OBSERVATION))
    policy.name = name
    return policy
