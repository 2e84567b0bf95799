"""Model selection on the decided score, from the recorded ``validation`` suite's exact labels.

An agent is played by its decision rule (``train.decision``: release when its score exceeds a
threshold chosen on validation), so the checkpoint to keep is the one whose *decided* validation
objective (``handover_gym.objective``: the env's return, which prices latency) is best, not its
argmax's.  At every selection point of a training run on recordings
(``train.training_run`` with ``replay_dataset``), ``DecidedSelection.evaluate``:

1. scores every recorded validation episode's never-release observations with the model
   (``score_traces``: each episode's sequence in one batched pass, ``AgentPolicy.release_scores``,
   the frame stack built as ``VecFrameStack`` builds it, zeros before the first observation --
   the bits ``AgentPolicy.release_score`` gives one observation at a time, hence the decisions
   ``act`` takes when the agent plays: ``train.batch_invariant``; RecurrentPPO's LSTM stepped over
   the episodes in lockstep, in the same arithmetic, with the same bits as one at a time);
2. takes ``train.decision.candidates``' thresholds (the argmax's and every distinct per-episode
   peak score), and for each the first step whose score exceeds it in each episode;
3. reads that release's status and latency from the episode's exact label (``replay.label``: what
   a release at each step earns, from played branches; checked against full plays:
   docs/harness.md, "Labels against full plays"), the never-release end's when it never releases:
   no physics at all;
4. keeps ``train.decision.best_threshold``'s choice.

The recording is the one door's suite: ``load_validation`` refuses a file whose episodes are not
``validation``'s first episodes with the selection seeds (both in ``train.episodes``).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from handover_gym import replay
from handover_gym.objective import rule_figures
from train.agent_policy import AgentPolicy
from train.decision import ARGMAX, best_threshold, candidates
from train.episodes import labelled_outcome, load_validation


def score_traces(model, algo: str, episodes: list[replay.RecordedEpisode], observation: str = "features",
                 window: int = 5) -> list[np.ndarray]:
    """Each episode's ``release_score`` at every step 0..steps-1 of its never-release rollout."""
    policy = AgentPolicy(model, algo)
    sequences = [e.observations(observation, window)[:e.steps] for e in episodes]
    if not policy.recurrent:
        return [policy.release_scores(s) for s in sequences]
    longest, n = max(len(s) for s in sequences), len(sequences)
    padded = np.zeros((longest, n, sequences[0].shape[1]), np.float32)
    for i, s in enumerate(sequences):
        padded[:len(s), i] = s
    hidden, cell = policy.actor.initial_state(n)
    out = np.empty((longest, n))
    for k in range(longest):  # every episode's LSTM in lockstep: a row's bits do not depend on the others
        logits, hidden, cell = policy.actor.step(padded[k], hidden, cell)
        out[k] = policy.release_scores_of(logits)
    return [out[:len(s), i] for i, s in enumerate(sequences)]


def first_above(trace: np.ndarray, threshold: float) -> int | None:
    """The first step whose score exceeds ``threshold`` (the rule's release), or None."""
    above = np.flatnonzero(trace > threshold)
    return int(above[0]) if len(above) else None


def decided_scores(episodes: list[replay.RecordedEpisode], traces: list[np.ndarray], thresholds) -> dict:
    """``{threshold: rule_figures}`` (the objective and its figures), as
    ``train.classifier.replay_rules`` gives them by branches, from the labels."""
    scores = {}
    for threshold in thresholds:
        scores[threshold] = rule_figures([labelled_outcome(e, first_above(t, threshold)) for e, t in zip(episodes, traces)])
    return scores


class DecidedSelection:
    """The decided validation score of a model of ``algo`` on the recording at ``path`` (its
    first ``episodes``, recorded with the physics of ``env_kwargs``; module docstring)."""

    def __init__(self, algo: str, path: Path | str, episodes: int, env_kwargs: dict | None = None):
        env_kwargs = env_kwargs or {}
        self.algo = algo
        self.observation, self.window = env_kwargs.get("observation", "features"), env_kwargs.get("window", 5)
        self.observation_kwargs = {"observation": self.observation, "window": self.window}  # the decision file's
        self.episodes = load_validation(path, episodes, env_kwargs)

    def evaluate(self, model) -> dict:
        """The evaluation's entry: the decided rule's ``rule_figures`` (``objective``, ``success_rate``,
        ...), its ``threshold``, the argmax's ``argmax_success_rate``, every candidate's score
        (``candidates``)."""
        started = time.perf_counter()
        traces = score_traces(model, self.algo, self.episodes, self.observation, self.window)
        thresholds = candidates(self.algo, traces, every_peak=True)
        scores = decided_scores(self.episodes, traces, thresholds)
        best = best_threshold(scores)
        return {**scores[best], "threshold": best,
                "episodes": len(self.episodes), "argmax_success_rate": scores[ARGMAX[self.algo]]["success_rate"],
                "candidates": {str(t): scores[t] for t in thresholds}, "selection_s": time.perf_counter() - started}
