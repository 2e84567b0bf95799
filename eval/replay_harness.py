"""The harness by replay (issue 23): each episode recorded once, every policy scored on it.

Until a policy releases, its episode is the never-release rollout (``handover_gym.replay``).  So
for one episode of a suite: record it once (observations, snapshots), let every policy act on the
recorded observation sequence (a stateful policy runs over it as over the env's: ``reset`` then one
``act`` per observation), and play only each policy's release, from the nearest snapshot.  A
policy that never releases ends with the recorded end.  Every record equals ``harness.run_episode``'s
for the same policy, scenario and seed (status, every outcome figure, truncation, steps); only
``wall_s`` differs: the policy's scoring and branch, plus its share of the recording (the
recording's time over the policies scored on it).

``oracle`` (``ORACLE``) is a privileged reference, not a policy: it releases at the first step whose
exact label (``replay.label``) is a handover, the earliest right release, and holds when there is
none.  It reads the simulator's outcome of every release, so it is the ceiling of a suite; only
the replay harness plays it, its rows are marked privileged (``policy_label``), and nothing that
learns or selects (``train``) may read it.
"""

from __future__ import annotations

import time
from typing import Callable

from eval.harness import OUTCOME_FIGURES, TRUNCATED, _default_policy_factory
from handover_gym import replay
from handover_gym.observations import DEFAULT_WINDOW
from handover_gym.scenarios import Scenario


ORACLE = "oracle"


def policy_label(name: str) -> str:
    """A policy's name in a table: the oracle's marked privileged."""
    return f"{name} (privileged)" if name == ORACLE else name


def release_step(policy, observations, validate: Callable[[object], bool]) -> int | None:
    """The first step at which ``policy`` (reset here) releases on ``observations`` (None: never);
    each action is checked by ``validate`` (the env's own check: a bad action raises as in play)."""
    policy.reset()
    for k in range(len(observations) - 1):  # the last observation is the episode's end: no action
        if validate(policy.act(observations[k])):
            return k
    return None


def branch_record(branch: replay.Branch, name: str, index: int | None, seed: int, scenario: dict,
                  wall_s: float) -> dict:
    """``harness.run_episode``'s record of a policy whose episode ended as ``branch``."""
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
    seed)`` records the episode and returns one record per name (``harness.run_episode``'s)."""

    def __init__(self, env_kwargs: dict, policy_factory: Callable | None, policy_names: list[str]):
        factory = policy_factory or _default_policy_factory
        self.env = replay.recording_env(env_kwargs)
        self.mode = env_kwargs.get("observation", "features")
        self.window = env_kwargs.get("window", DEFAULT_WINDOW)
        self.policies = {name: factory(name) for name in policy_names if name != ORACLE}

    def __call__(self, task: tuple[list[str], int, Scenario, int]) -> list[dict]:
        names, index, scenario, seed = task
        episode = replay.record_episode(self.env, scenario, seed, index)
        observations = episode.observations(self.mode, self.window)
        share_s = episode.record_wall_s / len(names)
        records = []
        for name in names:
            started = time.perf_counter()
            if name == ORACLE:
                replay.label(self.env, episode)
                k = episode.oracle_step()
            else:
                k = release_step(self.policies[name], observations, self.env._validate_action)
            branch = replay.play_release(self.env, episode, k)
            records.append(branch_record(branch, name, index, seed, episode.scenario,
                                         share_s + time.perf_counter() - started))
        return records
