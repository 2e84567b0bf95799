"""Do the shipped agents decide otherwise when scored by ``train.batch_invariant`` (float64, a fixed
order of operations) than by their torch modules (float32), the path they were chosen and shipped
with?  Each episode of ``test``[:N] and the whole ``validation`` is recorded never releasing; each
agent's score is computed at every step both ways, one observation at a time, and the steps where
``score > threshold`` differs are counted, with the episodes whose first such step (the release,
before the classifier's confirmation) moves.  Prints JSON.

    MUJOCO_GL=egl .venv/bin/python tools/scoring_against_torch.py 300

What it measured: docs/harness.md ("Batched scoring, bit for bit").
"""

from __future__ import annotations

import json
import sys

import numpy as np
import torch

from eval.policies import make_policy
from handover_gym import replay
from handover_gym.suites import load_suite
from train.classifier import stacked_frames

AGENTS = ("ppo", "dqn", "recurrent-ppo", "classifier")


def torch_scores(policy, observations: np.ndarray) -> np.ndarray:
    """The agent's score at every step through its torch modules, one observation at a time."""
    out = []
    with torch.no_grad():
        if policy.name == "classifier":
            for row in torch.from_numpy(stacked_frames(observations.astype(np.float32), policy.frames)):
                z = (row[None] - torch.from_numpy(policy.mean)) / torch.from_numpy(policy.std)
                out.append(float(torch.sigmoid(policy.net(z))[0, 0]))
            return np.array(out)
        sb3 = policy.model.policy
        if policy.recurrent:
            zeros = torch.zeros(sb3.lstm_hidden_state_shape)
            state = (zeros, zeros)
            for k, o in enumerate(observations):
                distribution, state = sb3.get_distribution(torch.from_numpy(o[None].astype(np.float32)), state,
                                                           torch.tensor([1.0 if k == 0 else 0.0]))
                out.append(float(distribution.distribution.probs[0, 1]))
            return np.array(out)
        for row in torch.from_numpy(stacked_frames(observations.astype(np.float32), policy.frames)):
            if hasattr(sb3, "q_net"):
                q = sb3.q_net(row[None])
                out.append(float(q[0, 1] - q[0, 0]))
            else:
                out.append(float(sb3.get_distribution(row[None]).distribution.probs[0, 1]))
    return np.array(out)


def batch_invariant_scores(policy, observations: np.ndarray) -> np.ndarray:
    policy.reset()
    score = policy.probability if policy.name == "classifier" else policy.release_score
    return np.array([score(o) for o in observations])


def first_above(scores: np.ndarray, threshold: float) -> int | None:
    above = np.flatnonzero(scores > threshold)
    return int(above[0]) if len(above) else None


def main(test_episodes: int) -> dict:
    env = replay.recording_env({})
    policies = {name: make_policy(name) for name in AGENTS}
    result = {}
    for suite, count in (("test", test_episodes), ("validation", 200)):
        rows = {name: {"episodes": count, "steps": 0, "steps_deciding_otherwise": 0, "episodes_deciding_otherwise": 0,
                       "first_release_moved": 0, "closest_torch_score_to_threshold": np.inf} for name in AGENTS}
        for i, scenario in enumerate(load_suite(suite)[:count]):
            episode = replay.record_episode(env, scenario, i, i)
            observations = episode.observations()[:episode.steps]
            for name, policy in policies.items():
                mine, theirs = batch_invariant_scores(policy, observations), torch_scores(policy, observations)
                otherwise = int(((mine > policy.threshold) != (theirs > policy.threshold)).sum())
                row = rows[name]
                row["steps"] += len(observations)
                row["steps_deciding_otherwise"] += otherwise
                row["episodes_deciding_otherwise"] += otherwise > 0
                row["first_release_moved"] += first_above(mine, policy.threshold) != first_above(theirs, policy.threshold)
                row["closest_torch_score_to_threshold"] = min(row["closest_torch_score_to_threshold"],
                                                              float(np.abs(theirs - policy.threshold).min()))
        result[suite] = rows
    env.close()
    return result


if __name__ == "__main__":
    print(json.dumps(main(int(sys.argv[1])), indent=1))
