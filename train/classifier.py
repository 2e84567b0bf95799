"""The supervised reference: a small MLP told, at every sample, whether releasing now is right.

It answers whether the RL agents' failures are exploration or missing information: trained on the
same observations (``features``, the last ``FRAMES`` stacked as the agents see them) from the same
training distribution, with the answer given, it shows how well the observation tells a pull.

* **Data**: ``episodes`` rollouts of the env's training distribution (its own sampler, seeds
  ``DATA_SEED + i``, never a suite) in which the hand never releases, so that every episode runs
  through its pull; one labelled sample per step.
* **Label**: ``release_is_right(info)``, the one place that says what a right release is.  On v0 it
  was ``info["pull_in_progress"]`` (a pull has begun; any release from then on handed over); on v1
  it is ``info["receiver_can_carry"]``: a pull's grip is closed and already holds the object's
  weight (``Person.can_carry``), so a release now hands over instead of dropping.
* **Model**: inputs standardised by the training data's mean and std; 2 hidden layers of 64 (ReLU);
  binary cross-entropy weighted by the class ratio; Adam.
* **Threshold**: the release fires when the predicted probability crosses ``threshold``, chosen
  among ``THRESHOLDS`` by success rate on the first ``validation_episodes`` of the validation suite
  (``train.selection``, which refuses any other suite).
* **Files**: ``classifier.pt`` (a torch state dict, loaded with ``weights_only=True``) and
  ``classifier.json`` (sizes, standardisation, threshold, the validation figures) beside it.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from handover_gym.env import ShadowHandoverEnv
from train.selection import evaluate_on_validation

FRAMES = 4  # as the PPO and DQN configs' frame_stack: the same information
HIDDEN = 64
DATA_SEED = 500_000  # far from the other seeds of the project
# the class-weighted loss (pos_weight ~2.3) inflates the probabilities, and a false release costs as
# much as a missed pull while the release may come any of ~125 pull samples: the best thresholds
# sit high (a v0 pilot's best was its highest candidate, 0.98; on v1, 0.999), so the grid reaches 0.9999
THRESHOLDS = (0.5, 0.8, 0.9, 0.95, 0.98, 0.99, 0.995, 0.999, 0.9995, 0.9999)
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


def fit(inputs: np.ndarray, labels: np.ndarray, seed: int = 0):
    """The trained network and the standardisation (mean, std) of its inputs."""
    import torch

    torch.manual_seed(seed)
    mean, std = inputs.mean(0), inputs.std(0) + 1e-6
    x = torch.as_tensor((inputs - mean) / std)
    y = torch.as_tensor(labels)
    net = build_network(inputs.shape[1])
    positive = float(labels.mean())
    loss_fn = torch.nn.BCEWithLogitsLoss(pos_weight=torch.tensor((1 - positive) / max(positive, 1e-6)))
    optimiser = torch.optim.Adam(net.parameters(), lr=LEARNING_RATE)
    generator = torch.Generator().manual_seed(seed)
    for _ in range(EPOCHS):
        for batch in torch.randperm(len(x), generator=generator).split(BATCH):
            optimiser.zero_grad()
            loss_fn(net(x[batch])[:, 0], y[batch]).backward()
            optimiser.step()
    return net, mean, std


class ClassifierPolicy:
    """Release when the classifier's probability of "release is right" exceeds ``threshold``."""

    name = "classifier"

    def __init__(self, net, mean: np.ndarray, std: np.ndarray, frames: int, threshold: float):
        self.net, self.mean, self.std, self.frames, self.threshold = net, mean, std, frames, threshold
        self.reset()

    def reset(self) -> None:
        self.stack = FrameStack(self.frames, self.mean.shape[0] // self.frames)

    def probability(self, observation: np.ndarray) -> float:
        import torch

        x = (self.stack.push(np.asarray(observation, dtype=np.float32)) - self.mean) / self.std
        with torch.no_grad():
            return float(torch.sigmoid(self.net(torch.as_tensor(x[None], dtype=torch.float32)))[0, 0])

    def act(self, observation: np.ndarray) -> int:
        return int(self.probability(observation) > self.threshold)

    def save(self, path: Path, extra: dict) -> None:
        import torch

        path.parent.mkdir(parents=True, exist_ok=True)
        torch.save(self.net.state_dict(), path)
        meta = {"inputs": int(self.mean.shape[0]), "hidden": HIDDEN, "frames": self.frames,
                "threshold": self.threshold, "mean": self.mean.tolist(), "std": self.std.tolist(), **extra}
        path.with_suffix(".json").write_text(json.dumps(meta, indent=1) + "\n")

    @classmethod
    def load(cls, path: Path | str) -> "ClassifierPolicy":
        import torch

        path = Path(path)
        if not path.exists() or not path.with_suffix(".json").exists():
            raise ValueError(f"classifier: no {path} with its .json beside it")
        meta = json.loads(path.with_suffix(".json").read_text())
        net = build_network(meta["inputs"], meta["hidden"])
        net.load_state_dict(torch.load(path, weights_only=True))
        net.eval()
        return cls(net, np.asarray(meta["mean"], np.float32), np.asarray(meta["std"], np.float32),
                   meta["frames"], float(meta["threshold"]))


def train_classifier(out: Path | str, episodes: int = 300, validation_episodes: int = 40, seed: int = 0) -> dict:
    """Collect, fit, choose the threshold on validation, save ``out/classifier.pt`` (+ ``.json``)."""
    import torch

    torch.set_num_threads(1)
    started = time.perf_counter()
    inputs, labels = collect(episodes)
    net, mean, std = fit(inputs, labels, seed)
    policy = ClassifierPolicy(net, mean, std, FRAMES, THRESHOLDS[0])
    scores = {}
    for threshold in THRESHOLDS:
        policy.threshold = threshold
        scores[threshold] = evaluate_on_validation(policy.reset, policy.act, validation_episodes)
    policy.threshold = max(THRESHOLDS, key=lambda t: scores[t]["success_rate"])  # first of equals
    extra = {"samples": int(len(labels)), "positive_fraction": float(labels.mean()), "episodes": episodes,
             "seed": seed, "validation": {str(t): s for t, s in scores.items()},
             "wall_s": time.perf_counter() - started}
    policy.save(Path(out) / "classifier.pt", extra)
    return {"threshold": policy.threshold, **extra}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="train the supervised reference classifier")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--validation-episodes", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    print(json.dumps(train_classifier(args.out, args.episodes, args.validation_episodes, args.seed), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
