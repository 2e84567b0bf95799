"""The decision rule of a trained agent, chosen on ``validation`` only: release when its score exceeds a threshold.

Playing a stopping policy by its argmax throws away what it knows: a good stochastic stopping
policy releases with a small probability per step inside the window, and its argmax never
releases.  As the classifier's threshold is (``train.classifier``), the agent's is chosen
on validation: release when ``AgentPolicy.release_score`` -- tau on pi(release) for PPO and
RecurrentPPO, kappa on Q(release) - Q(hold) for DQN -- exceeds it.

* **Candidates**: the argmax's own threshold (``ARGMAX``: 0.5 on a probability, 0 on a Q-gap)
  and, choosing from labels (``train.replay_selection``: no physics), every distinct per-episode
  peak score of the validation episodes' never-release rollouts -- a threshold between two
  episodes' peaks changes whether one of them releases at all, so no grid decides the choice; by
  played branches (this module's ``handover decide`` on the real env), whose cost grows with every
  (episode, release step) tried, ``QUANTILES`` of those peaks.
* **Selection by replay** (``train.classifier.replay_rules``, the classifier's): until it releases
  the policy holds, so its scores up to any release are those of its never-release rollout; each
  candidate's release step per episode follows, and each distinct (episode, step) is played once,
  as a branch from the recorded rollout's nearest snapshot (``train.episodes.recorded_validation``).
* **Choice**: the declared objective (``handover_gym.objective``: the env's return, which prices a
  handover's latency), then success, then fewer false releases (``choice_key``); a full tie to the
  higher threshold.
* **File**: ``<agent>.decision.json`` beside the agent's zip (``best.zip`` -> ``best.decision.json``),
  written atomically, with the SHA-256 of the zip it was chosen for (``model_sha256``; the zip is
  hashed before and after, so a zip replaced meanwhile is an error, not a stale threshold);
  ``train.agent_policy.make_agent`` plays the agent with it, and refuses it beside another zip.

    handover decide --algo dqn --agent runs/dqn/seed-0/best.zip --episodes 200
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from handover_gym.objective import choice_key
from handover_gym.run_files import file_sha256, write_atomically
from train.agent_policy import (DEFAULT_OBSERVATION, SB3_ALGOS, AgentPolicy, checked_model_data, decision_path,
                                load_model)
from train.classifier import first_release, replay_rules, score_trace
from train.episodes import recorded_validation, validation_scenarios

ARGMAX = {"ppo": 0.5, "recurrent-ppo": 0.5, "dqn": 0.0, "qr-dqn": 0.0}  # argmax: pi > 1/2, or Q-gap > 0
RULES = {"ppo": "pi(release) > tau", "recurrent-ppo": "pi(release) > tau", "dqn": "Q(release) - Q(hold) > kappa",
         "qr-dqn": "Q(release) - Q(hold) > kappa (Q: the mean of the quantiles)"}
QUANTILES = np.linspace(0.05, 0.95, 10)  # ten candidates: ~10 replays per episode on top of the rollout
DEFAULT_EPISODES = 200  # the selection slice: standard error of a success rate ~0.03


def candidates(algo: str, traces: list[np.ndarray], every_peak: bool = False) -> list[float]:
    """The thresholds tried (module docstring): the argmax's, and every distinct peak score of the
    episodes (``every_peak``) or ``QUANTILES`` of them."""
    peaks = np.array([trace.max() for trace in traces if len(trace)])
    chosen = np.unique(peaks) if every_peak else np.quantile(peaks, QUANTILES)
    return sorted({ARGMAX[algo], *(float(p) for p in chosen)})


def best_threshold(scores: dict[float, dict]) -> float:
    """The candidate of the best ``choice_key`` (the declared objective, then success, then fewer
    false releases); a full tie to the higher threshold (module docstring: Choice)."""
    return max(scores, key=lambda t: (*choice_key(scores[t]), t))


def choose_threshold(algo: str, agent: Path | str, episodes: int = DEFAULT_EPISODES) -> dict:
    """Choose the agent's threshold on the first ``episodes`` validation episodes and write its
    decision file; returns what the file holds.  The arguments (the algorithm, the episode count,
    the zip being a model of ``algo``) are checked before the model loads."""
    if algo not in SB3_ALGOS:
        raise ValueError(f"algo must be one of {SB3_ALGOS}, got {algo!r}")
    if isinstance(episodes, bool) or not isinstance(episodes, int):
        raise ValueError(f"episodes must be an integer, got {episodes!r}")
    validation_scenarios(episodes=episodes)  # the episode range, checked before the model loads
    checked_model_data(algo, agent)
    import torch

    torch.set_num_threads(1)  # one policy, one observation at a time (train.agent_policy.make_agent)
    started = time.perf_counter()
    model_sha256 = file_sha256(agent)
    policy = AgentPolicy(load_model(algo, agent), algo)
    env, recorded = recorded_validation(episodes)
    traces = [score_trace(episode, policy.reset, policy.release_score) for episode in recorded]
    thresholds = candidates(algo, traces)
    scores = replay_rules(env, recorded, traces, thresholds, lambda trace, t: first_release(trace, t, 1))
    if file_sha256(agent) != model_sha256:
        raise ValueError(f"{agent} was replaced while its threshold was chosen; choose it again")
    return write_decision(algo, agent, model_sha256, episodes, scores, time.perf_counter() - started)


def write_decision(algo: str, agent: Path | str, model_sha256: str, episodes: int, scores: dict[float, dict],
                   wall_s: float, selection: str = "branches", observation: dict | None = None) -> dict:
    """Write ``agent``'s decision file for the candidates' validation ``scores`` (its threshold:
    ``best_threshold``), atomically; returns what it holds.  ``selection`` says how the statuses
    were found: played ``branches``, or the recording's exact ``labels`` (``train.replay_selection``).
    ``observation``: the env arguments of what the agent sees (``{"observation": mode, "window":
    samples}``, as it was trained and selected), which the harness plays it on
    (``train.agent_policy.AgentPolicy.observation_kwargs``); None: the env's default."""
    best = best_threshold(scores)
    decision = {"algo": algo, "rule": RULES[algo], "threshold": best, "model_sha256": model_sha256,
                "validation_episodes": episodes, "selection": selection,
                "observation": observation or dict(DEFAULT_OBSERVATION),
                "validation": scores[best], "argmax": {"threshold": ARGMAX[algo], **scores[ARGMAX[algo]]},
                "candidates": {str(t): scores[t] for t in sorted(scores)}, "wall_s": wall_s}
    write_atomically(decision_path(agent), (json.dumps(decision, indent=1) + "\n").encode())
    return decision


def build_parser(prog: str | None = None) -> argparse.ArgumentParser:
    """``handover decide``'s command line."""
    parser = argparse.ArgumentParser(prog=prog, description="choose an agent's release threshold on validation")
    parser.add_argument("--algo", required=True, choices=SB3_ALGOS)
    parser.add_argument("--agent", type=Path, required=True, help="the agent's zip (e.g. runs/dqn/seed-0/best.zip)")
    parser.add_argument("--episodes", type=int, default=DEFAULT_EPISODES)
    return parser


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    args = build_parser(prog).parse_args(argv)
    try:
        decision = choose_threshold(args.algo, args.agent, args.episodes)
    except (ValueError, OSError) as err:
        print(f"train.decision: {err}", file=sys.stderr)
        return 2
    print(json.dumps({k: decision[k] for k in ("rule", "threshold", "validation", "argmax")}, indent=1))
    return 0


if __name__ == "__main__":  # the command of the previous layout, for one release
    from handover_gym.moved_modules import warn_old_command

    warn_old_command("handover decide")
    raise SystemExit(main())
