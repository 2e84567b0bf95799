"""The supervised reference: a small MLP told, at every sample, whether releasing now is right.

It answers whether the RL agents' failures are exploration or missing information: trained on the
same observations (``features``, the last ``FRAMES`` stacked as the agents see them, or any other
mode of the env, e.g. ``raw_changes``, flattened, unstacked) from the same training distribution,
with the answer given, it shows how well the observation tells a pull.

* **Data**: ``episodes`` rollouts of the env's training distribution (its own sampler, seeds
  ``DATA_SEED + i``, never a suite) in which the hand never releases, so that every episode runs
  through its pull; one labelled sample per step.
* **Label**: ``release_is_right(info)``, the one place that says what a right release is.  On v0 it
  was ``info["pull_in_progress"]`` (a pull has begun; any release from then on handed over); on v1
  it is ``info["receiver_can_carry"]``: a pull's grip is closed and already holds the object's
  weight (``Person.can_carry``), so a release now hands over instead of dropping.
* **Model**: inputs standardised by the training data's mean and std; 2 hidden layers of ``hidden``
  (default 64; ReLU); binary cross-entropy weighted by the class ratio; Adam over ``epochs`` passes
  of ``batch_size`` samples (defaults 20 of 512).
* **Rule**: the release fires when the predicted probability has exceeded ``threshold`` at
  ``confirm`` consecutive samples (``confirm`` = 1: at the first crossing; more trades latency,
  10 ms a sample, for fewer releases on a transient).  The pair is chosen among ``THRESHOLDS`` x
  ``CONFIRMS`` by the declared objective (``handover_gym.objective``: the env's return, which prices
  latency), then success, then fewer false releases, on the first ``validation_episodes`` of the
  validation suite (``train.episodes``, which refuses any other suite).
* **Selection by replay** (``select_rule``): until it releases, the policy holds, so each
  validation episode's observations up to any release are those of its never-release rollout (the
  env is deterministic per seed).  One such rollout per episode gives the probability at every
  sample, hence each rule's release step; each distinct (episode, release step) is then played once
  with the release at that step.  The rollouts are recorded once (``train.episodes.recorded_validation``):
  a rule's release is a branch from the recording's nearest snapshot, not a play from reset.  This is what ``evaluate_on_validation`` of every rule would
  give (tested), at a fraction of the cost.
* **Files**: ``classifier.pt`` (a torch state dict, loaded with ``weights_only=True``) and
  ``classifier.json`` (sizes, the observation it reads, standardisation, threshold, the validation
  figures) beside it.
"""

from __future__ import annotations

import argparse
import json
import pickle
import time
from pathlib import Path

import numpy as np

from handover_gym.env import ShadowHandoverEnv
from handover_gym.observations import (DEFAULT_OBSERVATION, FEATURES_DIM, OBSERVATION_MODES, check_observation_spec,
                                       observation_shape)
from handover_gym.objective import choice_key, rule_figures
from handover_gym import replay
from handover_gym.replay import recording_file
from handover_gym.replay import RecordedEpisode
from train.batch_invariant import network_of
from train.episodes import labelled_outcome, load_validation, recorded_validation

FRAMES = 4  # as the PPO and DQN configs' frame_stack: the same information
HIDDEN = 64
DATA_SEED = 500_000  # far from the other seeds of the project
# the class-weighted loss (pos_weight ~2.3) inflates the probabilities, and a false release costs as
# much as a missed pull while the release may come any of ~125 pull samples: the best thresholds
# sit high (a v0 pilot's best was its highest candidate, 0.98; on v1, 0.999), so the grid reaches 0.9999
THRESHOLDS = (0.5, 0.8, 0.9, 0.95, 0.98, 0.99, 0.995, 0.999, 0.9995, 0.9999)
CONFIRMS = (1, 2, 3, 5, 8, 12)  # consecutive samples above the threshold: 0-110 ms of added latency
EPOCHS, BATCH, LEARNING_RATE = 20, 512, 1e-3


def release_is_right(info: dict) -> bool:
    """The label: is releasing right at this sample?  (A pull's grip already carries the weight.)"""
    return bool(info["receiver_can_carry"])


class FrameStack:
    """The last ``frames`` observations concatenated oldest first, zeros before the episode's
    start (as SB3's ``VecFrameStack``)."""

    def __init__(self, frames: int, width: int):
        self.buffer = np.zeros(frames * width, dtype=np.float32)
        self.width = width

    def push(self, observation: np.ndarray) -> np.ndarray:
        self.buffer = np.roll(self.buffer, -self.width)
        self.buffer[-self.width:] = observation
        return self.buffer.copy()


def stacked_frames(observations: np.ndarray, frames: int) -> np.ndarray:
    """``FrameStack``'s output at every row of an episode's observations at once: (T, frames x
    width), row k the last ``frames`` observations up to k, oldest first, zeros before the first."""
    steps, width = observations.shape
    stacked = np.zeros((steps, frames, width), np.float32)
    for slot in range(frames):  # slot frames - 1 holds the newest
        lag = frames - 1 - slot
        stacked[lag:, slot] = observations[:steps - lag]
    return stacked.reshape(steps, frames * width)


def flat_rows(observations: np.ndarray) -> np.ndarray:
    """An episode's observations (T, *shape) as float32 rows (T, prod(shape)): a window mode's
    observation flattened, as the network reads it."""
    observations = np.asarray(observations, dtype=np.float32)
    return observations.reshape(len(observations), -1)


def episode_observations(episode: RecordedEpisode, observation: dict, cache: bool = True) -> np.ndarray:
    """The recorded episode's observations as the env gives them with ``observation``'s mode and window."""
    return episode.observations(observation["observation"], observation["window"], cache)


def recorded_data(episodes: list[RecordedEpisode], frames: int = FRAMES,
                  observation: dict = DEFAULT_OBSERVATION) -> tuple[np.ndarray, np.ndarray]:
    """(inputs, labels) of recorded episodes: every step's observation (``observation``'s mode and
    window, flattened; ``frames`` of it stacked), labelled by its exact label -- does a release on
    it hand over (``replay.label``: played branches, latency aside) -- where ``collect`` labels by
    ``release_is_right`` of the next step."""
    inputs = [stacked_frames(flat_rows(episode_observations(e, observation, cache=False)[:e.steps]), frames)
              for e in episodes]
    labels = [e.labels.handover.astype(np.float32) for e in episodes]
    return np.concatenate(inputs), np.concatenate(labels)


def collect(episodes: int, frames: int = FRAMES) -> tuple[np.ndarray, np.ndarray]:
    """(inputs (n, frames x 31), labels (n,)) from never-release rollouts of the training distribution."""
    env = ShadowHandoverEnv()
    inputs, labels = [], []
    for i in range(episodes):
        observation, info = env.reset(seed=DATA_SEED + i)
        stack = FrameStack(frames, observation.shape[-1])
        x = stack.push(observation)
        while True:
            inputs.append(x)
            observation, _, terminated, truncated, info = env.step(0)
            labels.append(release_is_right(info))  # the label of acting on x is what the next step finds
            x = stack.push(observation)
            if terminated or truncated:
                break
    return np.asarray(inputs, dtype=np.float32), np.asarray(labels, dtype=np.float32)


def build_network(inputs: int, hidden: int = HIDDEN):
    import torch

    return torch.nn.Sequential(torch.nn.Linear(inputs, hidden), torch.nn.ReLU(), torch.nn.Linear(hidden, hidden),
                               torch.nn.ReLU(), torch.nn.Linear(hidden, 1))


def fit(inputs: np.ndarray, labels: np.ndarray, seed: int = 0, hidden: int = HIDDEN, epochs: int = EPOCHS,
        batch_size: int = BATCH):
    """The trained network and the standardisation (mean, std) of its inputs."""
    import torch

    torch.manual_seed(seed)
    mean, std = inputs.mean(0), inputs.std(0) + 1e-6
    x = torch.as_tensor((inputs - mean) / std)
    y = torch.as_tensor(labels)
    net = build_network(inputs.shape[1], hidden)
    positive = float(labels.mean())
    loss_fn = torch.nn.BCEWithLogitsLoss(pos_weight=torch.tensor((1 - positive) / max(positive, 1e-6)))
    optimiser = torch.optim.Adam(net.parameters(), lr=LEARNING_RATE)
    generator = torch.Generator().manual_seed(seed)
    for _ in range(epochs):
        for batch in torch.randperm(len(x), generator=generator).split(batch_size):
            optimiser.zero_grad()
            loss_fn(net(x[batch])[:, 0], y[batch]).backward()
            optimiser.step()
    return net, mean, std


class ClassifierPolicy:
    """Release when the classifier's probability of "release is right" has exceeded ``threshold``
    at ``confirm`` consecutive samples, reading the env's ``observation_kwargs`` (mode and window;
    the harness gives it that observation).

    The network (its weights as they are when the policy is made) is evaluated by
    ``train.batch_invariant``: ``probability`` and ``act`` one observation at a time,
    ``probabilities`` and ``actions_over`` a whole episode's observations at once, with the same
    bits (``batchable``)."""

    name = "classifier"
    batchable = True

    def __init__(self, net, mean: np.ndarray, std: np.ndarray, frames: int, threshold: float, confirm: int = 1,
                 observation: dict = DEFAULT_OBSERVATION):
        self.net, self.mean, self.std, self.frames, self.threshold = net, mean, std, frames, threshold
        self.confirm, self.observation_kwargs = confirm, dict(observation)
        self.network = network_of(net, standardize=(mean, std))
        self.reset()

    def reset(self) -> None:
        self.stack = FrameStack(self.frames, self.mean.shape[0] // self.frames)
        self.samples_above = 0  # consecutive samples above the threshold, up to this one

    def probability(self, observation: np.ndarray) -> float:
        """The probability that releasing on this observation is right (the frame stack advanced)."""
        return float(self._probabilities(self.stack.push(np.asarray(observation, dtype=np.float32).ravel())[None])[0])

    def act(self, observation: np.ndarray) -> int:
        self.samples_above = self.samples_above + 1 if self.probability(observation) > self.threshold else 0
        return int(self.samples_above >= self.confirm)

    def probabilities(self, observations: np.ndarray) -> np.ndarray:
        """``probability`` of every observation of an episode's sequence (rows, from its first
        observation on, as after ``reset``), in one batched pass, with the same bits."""
        return self._probabilities(stacked_frames(flat_rows(observations), self.frames))

    def actions_over(self, observations: np.ndarray) -> np.ndarray:
        """``act``'s action (0 hold, 1 release) at every observation of an episode's sequence (as
        ``probabilities``): 1 where the last ``confirm`` probabilities up to it all exceed ``threshold``."""
        above = self.probabilities(observations) > self.threshold
        steps = np.arange(len(above))
        last_below = np.maximum.accumulate(np.where(above, -1, steps))  # -1 before the first sample not above
        return (steps - last_below >= self.confirm).astype(np.int64)

    def _probabilities(self, stacked: np.ndarray) -> np.ndarray:
        """The sigmoid of the network's output on rows of stacked observations."""
        return 1.0 / (1.0 + np.exp(-self.network(stacked)[:, 0]))

    def save(self, path: Path, extra: dict) -> None:
        import torch

        path.parent.mkdir(parents=True, exist_ok=True)
        torch.save(self.net.state_dict(), path)
        meta = {"inputs": int(self.mean.shape[0]), "hidden": int(self.net[0].out_features), "frames": self.frames,
                "observation": self.observation_kwargs, "threshold": self.threshold, "confirm": self.confirm,
                "mean": self.mean.tolist(),
                "std": self.std.tolist(), **extra}
        path.with_suffix(".json").write_text(json.dumps(meta, indent=1) + "\n")

    @classmethod
    def load(cls, path: Path | str) -> "ClassifierPolicy":
        """The policy of ``classifier.pt`` and its ``.json`` (``read_meta``); any fault of either
        file is a ValueError naming it."""
        import torch

        path = Path(path)
        meta = read_meta(path)
        net = build_network(meta["inputs"], meta["hidden"])
        try:
            net.load_state_dict(torch.load(path, weights_only=True))
        except (RuntimeError, EOFError, OSError, ValueError, pickle.UnpicklingError) as err:
            raise ValueError(f"{path}: not the state dict of the network its .json describes "
                             f"({' '.join(str(err).split())[:200]})") from None
        net.eval()
        return cls(net, np.asarray(meta["mean"], np.float32), np.asarray(meta["std"], np.float32),
                   meta["frames"], float(meta["threshold"]), int(meta["confirm"]), meta["observation"])


def _is_int(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def read_meta(path: Path) -> dict:
    """``path``'s ``.json`` (``ClassifierPolicy.save``), checked: ``frames`` and ``hidden`` integers
    >= 1, ``observation`` the env's mode and window (default ``features`` over 5 samples),
    ``inputs`` = frames x FEATURES_DIM (the env's features, stacked) or, for a window mode, one
    frame of its flattened observation, ``mean`` and ``std`` lists of ``inputs`` numbers,
    ``threshold`` in [0, 1), ``confirm`` an integer >= 1 (default 1)."""
    meta_path = path.with_suffix(".json")
    if not path.is_file() or not meta_path.is_file():
        raise ValueError(f"classifier: no {path} with its .json beside it")
    try:
        meta = json.loads(meta_path.read_text())
    except (ValueError, UnicodeDecodeError) as err:
        raise ValueError(f"{meta_path}: not readable JSON ({err})") from None
    if not isinstance(meta, dict):
        raise ValueError(f"{meta_path}: must hold a JSON object, got {type(meta).__name__}")
    meta = {"confirm": 1, "observation": DEFAULT_OBSERVATION, **meta}
    missing = [k for k in ("inputs", "hidden", "frames", "threshold", "mean", "std") if k not in meta]
    if missing:
        raise ValueError(f"{meta_path}: missing key(s) {missing}")
    for key in ("frames", "hidden", "confirm"):
        if not (_is_int(meta[key]) and meta[key] >= 1):
            raise ValueError(f"{meta_path}: {key} must be an integer >= 1, got {meta[key]!r}")
    seen = meta["observation"]
    try:
        check_observation_spec(seen)
        frame = int(np.prod(observation_shape(seen["observation"], seen["window"])))
    except ValueError as err:
        raise ValueError(f"{meta_path}: {err}") from None
    if seen["observation"] != "features" and meta["frames"] != 1:
        raise ValueError(f"{meta_path}: frames must be 1 with observation {seen['observation']!r} (its window is its "
                         f"history), got {meta['frames']!r}")
    if meta["inputs"] != meta["frames"] * frame:
        raise ValueError(f"{meta_path}: inputs must be frames x {frame} = {meta['frames'] * frame} "
                         f"(the observation {seen['observation']!r} over {seen['window']} samples, flattened, stacked), "
                         f"got {meta['inputs']!r}")
    for key in ("mean", "std"):
        values = meta[key]
        if not (isinstance(values, list) and len(values) == meta["inputs"]
                and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)):
            raise ValueError(f"{meta_path}: {key} must be a list of {meta['inputs']} numbers (one per input)")
    threshold = meta["threshold"]
    if not (isinstance(threshold, (int, float)) and not isinstance(threshold, bool) and 0 <= threshold < 1):
        raise ValueError(f"{meta_path}: threshold must be a number in [0, 1), got {threshold!r}")
    return meta


def first_release(probabilities: np.ndarray, threshold: float, confirm: int) -> int | None:
    """The first sample at which ``probabilities`` has exceeded ``threshold`` ``confirm`` samples
    in a row (``ClassifierPolicy.act``'s rule), or None."""
    run = 0
    for step, above in enumerate(probabilities > threshold):
        run = run + 1 if above else 0
        if run >= confirm:
            return step
    return None


class ReleaseAtStep:
    """Hold, and release at call ``step`` (None: never)."""

    def __init__(self, step: int | None):
        self.step = step

    def reset(self) -> None:
        self.calls = 0

    def act(self, observation: np.ndarray) -> int:
        self.calls += 1
        return int(self.step is not None and self.calls > self.step)


def score_trace(episode: RecordedEpisode, reset, score, observation: dict = DEFAULT_OBSERVATION) -> np.ndarray:
    """A policy's ``score`` of every sample of the episode's never-release rollout (``reset``
    first), on its recorded observations of ``observation``'s mode and window (those the env
    gives, bit for bit)."""
    reset()
    observations = episode_observations(episode, observation)
    return np.asarray([score(observations[k]) for k in range(episode.steps)])


def replay_rules(env: ShadowHandoverEnv, episodes: list[RecordedEpisode], traces: list[np.ndarray], rules,
                 release_step) -> dict:
    """``{rule: rule_figures}`` (the declared objective and its figures): each recorded episode with
    the release at ``release_step(trace, rule)`` (None: never), each distinct (episode, step)'s
    branch played once from its nearest snapshot (``replay.play_release``, on ``env``, the
    recording's env)."""
    outcomes: dict[tuple[int, int | None], tuple[str, float | None]] = {}
    scores = {}
    for rule in rules:
        played = []
        for i, episode in enumerate(episodes):
            step = release_step(traces[i], rule)
            if (i, step) not in outcomes:
                branch = replay.play_release(env, episode, step)
                outcomes[i, step] = branch.status, branch.latency_s
            played.append(outcomes[i, step])
        scores[rule] = rule_figures(played)
    return scores


def select_rule(policy: ClassifierPolicy, episodes: int, thresholds=THRESHOLDS, confirms=CONFIRMS) -> dict:
    """``{(threshold, confirm): {"success_rate", "false_release_rate", "statuses"}}`` on the first
    ``episodes`` validation scenarios, by replay of their recordings (module docstring)."""
    env, recorded = recorded_validation(episodes)
    probabilities = [score_trace(episode, policy.reset, policy.probability, policy.observation_kwargs) for episode in recorded]
    return replay_rules(env, recorded, probabilities, [(t, c) for t in thresholds for c in confirms],
                        lambda trace, rule: first_release(trace, *rule))


def best_rule(scores: dict) -> tuple[float, int]:
    """The best ``choice_key`` (the declared objective, then success, then fewer false releases);
    a full tie to the first in the grid."""
    return max(scores, key=lambda rule: choice_key(scores[rule]))


def choose_rule(policy: ClassifierPolicy, validation_episodes: int) -> dict:
    """Set the policy's (threshold, confirm) to the best on validation; returns the JSON's extra."""
    scores = select_rule(policy, validation_episodes)
    policy.threshold, policy.confirm = best_rule(scores)
    return {"validation_episodes": validation_episodes,
            "validation": {f"{t}x{c}": score for (t, c), score in scores.items()}}


def choose_rule_by_labels(policy: ClassifierPolicy, validation: list[RecordedEpisode]) -> dict:
    """``choose_rule`` on a recording of the validation suite (``train.episodes.load_validation``):
    each rule's release read from the episodes' exact labels instead of played branches."""
    probabilities = [score_trace(episode, policy.reset, policy.probability, policy.observation_kwargs)
                     for episode in validation]
    scores = {}
    for rule in [(t, c) for t in THRESHOLDS for c in CONFIRMS]:
        scores[rule] = rule_figures([labelled_outcome(e, first_release(trace, *rule))
                                     for e, trace in zip(validation, probabilities)])
    policy.threshold, policy.confirm = best_rule(scores)
    return {"validation_episodes": len(validation), "selection": "labels",
            "validation": {f"{t}x{c}": score for (t, c), score in scores.items()}}


def train_classifier(out: Path | str, episodes: int = 300, validation_episodes: int = 100, seed: int = 0,
                     dataset: list[Path | str] | None = None,
                     validation_dataset: Path | str | list[Path | str] | None = None,
                     observation: dict = DEFAULT_OBSERVATION, hidden: int = HIDDEN, epochs: int = EPOCHS,
                     batch_size: int = BATCH) -> dict:
    """Collect (or read the recorded training set ``dataset``, its first ``episodes``, exact
    labels), fit, choose the rule on validation (by branches, or from the labels of the
    recorded ``validation_dataset``), save ``out/classifier.pt`` (+ ``.json``).  ``observation``
    other than the default (``features``, ``FRAMES`` stacked) is read from the recordings, one
    frame, flattened."""
    import torch

    torch.set_num_threads(1)
    started = time.perf_counter()
    observation = dict(check_observation_spec(observation))  # a bad mode or window named first
    frames = FRAMES if observation["observation"] == "features" else 1
    for key, value in (("hidden", hidden), ("epochs", epochs), ("batch_size", batch_size)):
        if not (_is_int(value) and value >= 1):
            raise ValueError(f"{key} must be an integer >= 1, got {value!r}")
    if dataset is None:
        if observation != DEFAULT_OBSERVATION:
            raise ValueError(f"observation {observation!r} needs a recorded training set (--dataset); rollouts "
                             f"collect the default {DEFAULT_OBSERVATION!r}")
        inputs, labels = collect(episodes)
    else:
        recorded = [e for file in dataset for e in recording_file.load(file).episodes]
        if episodes > len(recorded):
            raise ValueError(f"episodes: {episodes} asked, the recordings hold {len(recorded)}")
        inputs, labels = recorded_data(recorded[:episodes], frames, observation)
        del recorded  # the episodes' arrays, no longer needed once the inputs are built
    net, mean, std = fit(inputs, labels, seed, hidden, epochs, batch_size)
    del inputs
    policy = ClassifierPolicy(net, mean, std, frames, THRESHOLDS[0], observation=observation)
    if validation_dataset is None:
        rule = choose_rule(policy, validation_episodes)
    else:
        rule = choose_rule_by_labels(policy, load_validation(validation_dataset, validation_episodes))
    source = {"data": "recorded, exact labels", "dataset": [str(f) for f in dataset]} if dataset else \
        {"data": "rollouts, receiver_can_carry"}
    extra = {"samples": int(len(labels)), "positive_fraction": float(labels.mean()), "episodes": episodes,
             "seed": seed, "epochs": epochs, "batch_size": batch_size, **source, **rule,
             "wall_s": time.perf_counter() - started}
    policy.save(Path(out) / "classifier.pt", extra)
    return {"threshold": policy.threshold, "confirm": policy.confirm, **extra}


def reselect(trained: Path | str, out: Path | str, validation_episodes: int = 100) -> dict:
    """A trained classifier's rule chosen anew on validation (its network and data figures kept),
    saved in ``out``."""
    import torch

    torch.set_num_threads(1)
    started = time.perf_counter()
    policy = ClassifierPolicy.load(trained)
    meta = read_meta(Path(trained))
    kept = {k: meta[k] for k in ("samples", "positive_fraction", "episodes", "seed") if k in meta}
    extra = {**kept, **choose_rule(policy, validation_episodes), "reselect_wall_s": time.perf_counter() - started}
    policy.save(Path(out) / "classifier.pt", extra)
    return {"threshold": policy.threshold, "confirm": policy.confirm, **extra}


def build_parser(prog: str | None = None) -> argparse.ArgumentParser:
    """``handover classifier``'s command line (``handover train --algo classifier`` is its defaults)."""
    parser = argparse.ArgumentParser(prog=prog, description="train the supervised reference classifier")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--validation-episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--reselect", type=Path, default=None,
                        help="a trained classifier.pt: keep its network, choose its rule anew on validation")
    parser.add_argument("--dataset", type=Path, action="append", default=None,
                        help="a recorded training set (handover record --episodes N --no-snapshots; repeatable): "
                        "its first --episodes episodes with exact labels, instead of rollouts")
    parser.add_argument("--validation-dataset", type=Path, action="append", default=None,
                        help="a recording of a selection suite (validation; repeatable: and validation-gentle): "
                        "the rule chosen from their labels")
    parser.add_argument("--observation", choices=OBSERVATION_MODES, default=DEFAULT_OBSERVATION["observation"],
                        help="the env's observation the classifier reads (a mode other than features: from --dataset, "
                        "one frame, flattened)")
    parser.add_argument("--window", type=int, default=DEFAULT_OBSERVATION["window"], help="its window (samples)")
    parser.add_argument("--hidden", type=int, default=HIDDEN, help="units of each of the 2 hidden layers")
    parser.add_argument("--epochs", type=int, default=EPOCHS)
    parser.add_argument("--batch-size", type=int, default=BATCH)
    return parser


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    args = build_parser(prog).parse_args(argv)
    if args.reselect:
        result = reselect(args.reselect, args.out, args.validation_episodes)
    else:
        result = train_classifier(args.out, args.episodes, args.validation_episodes, args.seed, args.dataset,
                                  args.validation_dataset, {"observation": args.observation, "window": args.window},
                                  args.hidden, args.epochs, args.batch_size)
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":  # the command of the previous layout, for one release
    from handover_gym.moved_modules import warn_old_command

    warn_old_command("handover classifier")
    raise SystemExit(main())
