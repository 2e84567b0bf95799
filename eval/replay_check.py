"""The release labels against full plays (issue 23, item 3): ``handover replay-check``.

For each suite, ``episodes`` episodes are drawn uniformly without replacement (``numpy`` seed
``seed``), each is recorded and labelled (``handover_gym.replay``), and ``steps_per_episode``
release steps are drawn uniformly from its steps; every (episode, step) pair is then played in
full from ``reset`` with a fresh env (release at that step, hold otherwise) and its status and
reward compared with the label's.  One JSON line per pair goes to ``OUT/pairs.jsonl`` as it is
played (so that a run cut short keeps its figures); ``OUT/replay_check.json`` holds the totals,
every miss, and the record and label costs per episode.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from handover_gym import replay
from handover_gym.env import ShadowHandoverEnv
from handover_gym.scenarios import Scenario
from handover_gym.suites import load_suite


def _full_play_end(env: ShadowHandoverEnv, scenario: Scenario, seed: int, release_step: int) -> tuple[str, float]:
    env.reset(seed=seed, options={"scenario": scenario})
    k = 0
    while True:
        _, reward, terminated, truncated, info = env.step(1 if k == release_step else 0)
        k += 1
        if terminated or truncated:
            return (replay.TRUNCATED if truncated else info["outcome"]["status"]), float(reward)


def check_labels(out: Path | str, suites=("validation", "test"), episodes: int = 100, steps_per_episode: int = 10,
                 seed: int = 0) -> dict:
    """Run the check (module docstring) and return its totals."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    recorder, reference = replay.recording_env(), ShadowHandoverEnv()
    pairs = misses = 0
    miss_list, record_s, label_s, label_plays, steps_total = [], [], [], [], []
    with (out / "pairs.jsonl").open("w") as log:
        for suite in suites:
            scenarios = load_suite(suite)
            for index in sorted(rng.choice(len(scenarios), size=min(episodes, len(scenarios)), replace=False)):
                index = int(index)
                episode = replay.record_episode(recorder, scenarios[index], seed=index, index=index)
                labels = replay.label(recorder, episode)
                record_s.append(episode.record_wall_s)
                label_s.append(labels.wall_s)
                label_plays.append(int(labels.played.sum()))
                steps_total.append(episode.steps)
                for k in sorted(int(k) for k in rng.integers(0, episode.steps, size=steps_per_episode)):
                    status, reward = _full_play_end(reference, scenarios[index], index, k)
                    ok = bool(status == labels.status[k] and reward == labels.reward[k])
                    entry = {"suite": suite, "index": index, "step": k, "steps": episode.steps,
                             "full_play": status, "label": str(labels.status[k]), "full_reward": reward,
                             "label_reward": float(labels.reward[k]), "played": bool(labels.played[k]), "ok": ok}
                    log.write(json.dumps(entry) + "\n")
                    log.flush()
                    pairs += 1
                    if not ok:
                        misses += 1
                        miss_list.append(entry)
    totals = {"pairs": pairs, "agree": pairs - misses, "misses": miss_list, "episodes": len(record_s),
              "record_s_per_episode_median": float(np.median(record_s)),
              "label_s_per_episode_median": float(np.median(label_s)),
              "label_plays_per_episode_median": float(np.median(label_plays)),
              "steps_per_episode_median": float(np.median(steps_total)),
              "record_s_per_step": float(np.sum(record_s) / np.sum(steps_total)),
              "label_s_per_step": float(np.sum(label_s) / np.sum(steps_total)),
              "finished": time.strftime("%Y-%m-%d %H:%M:%S")}
    (out / "replay_check.json").write_text(json.dumps(totals, indent=2) + "\n")
    return totals


def classifier_label_agreement(dataset: replay.Dataset) -> dict:
    """How the supervised classifier's label (``train.classifier.release_is_right``: the next
    step's ``info["receiver_can_carry"]`` is the label of acting on an observation) compares with
    the exact label (a release there hands over), over every step of a labelled recording."""
    counts = {"steps": 0, "differ": 0, "flag_true_exact_not_handover": 0, "flag_false_exact_handover": 0}
    for episode in dataset.episodes:
        flag, exact = episode.receiver_can_carry[1:], episode.labels.handover
        counts["steps"] += len(exact)
        counts["flag_true_exact_not_handover"] += int(np.sum(flag & ~exact))
        counts["flag_false_exact_handover"] += int(np.sum(~flag & exact))
    counts["differ"] = counts["flag_true_exact_not_handover"] + counts["flag_false_exact_handover"]
    return counts


def oracle_figures(dataset: replay.Dataset) -> dict:
    """The oracle's success (a handover where one is possible; holding where there is no pull and
    no release hands over) and its median latency (s) over a labelled recording."""
    latencies, successes = [], 0
    for episode in dataset.episodes:
        k = episode.oracle_step()
        if k is not None:
            latencies.append(float(episode.labels.latency_s[k]))
            successes += 1
        else:
            successes += episode.end_status == "held"
    return {"episodes": len(dataset.episodes), "success_rate": successes / len(dataset.episodes),
            "handovers": len(latencies), "latency_median_s": float(np.median(latencies)) if latencies else None}
