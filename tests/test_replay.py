"""Record once, replay exactly: snapshots, recorded observations, release labels."""

import numpy as np
import pytest

from handover_gym import replay

from handover_gym.replay import recording_file
from handover_gym.env import ShadowHandoverEnv
from handover_gym.objects import SHAPES, ObjectSpec
from handover_gym.scenarios import NON_PULL_EVENTS, PerturbationEvent, Scenario

PATIENCE_S = 0.8  # short episodes: a pull at 0.7 s is missed at 1.5 s


def short_scenario(k: int) -> Scenario:
    """Episode ``k``: one non-pull event (every type in turn) at 0.15 s, then a pull at 0.7 s (or
    none, every fifth episode, so that the no-pull outcomes are there too)."""
    event_type = NON_PULL_EVENTS[k % len(NON_PULL_EVENTS)]
    magnitude = 0.05 if event_type.startswith("rotate") else 1.5
    events = [PerturbationEvent(event_type, 0.15, 0.4, magnitude)]
    if k % 5 != 4:
        events.append(PerturbationEvent("pull", 0.7, 0.4, 4.0, grip_time=0.1 + 0.05 * (k % 4)))
    # a pull's scenario must last its onset + the scenario's own 2 s patience; the env's shorter
    # patience (PATIENCE_S) ends the episode at 1.5 s
    return Scenario(ObjectSpec(SHAPES[k % len(SHAPES)]), tuple(events), duration=2.7 if len(events) > 1 else 1.2)


def full_play(env, scenario, seed, release_step):
    """Every step's (observation, reward, terminated, truncated, info) of a full play."""
    observation, _ = env.reset(seed=seed, options={"scenario": scenario})
    steps, k = [], 0
    while True:
        result = env.step(1 if k == release_step else 0)
        steps.append(result)
        k += 1
        if result[2] or result[3]:
            return steps


def assert_same_steps(a, b):
    assert len(a) == len(b)
    for (obs_a, *rest_a), (obs_b, *rest_b) in zip(a, b):
        assert np.array_equal(obs_a, obs_b)
        assert rest_a == rest_b  # reward, terminated, truncated and the info dict, float for float


@pytest.mark.parametrize("version", [1, 2])
def test_a_branch_from_a_snapshot_equals_the_full_play(version):
    """10 episodes per version (every event type, with and without a pull) x 3 release steps
    (during the event, in the pull, late), each branch restored into another env from a snapshot
    taken 5-15 steps before the release: every later step equals the full play's."""
    reference = ShadowHandoverEnv(version=version, patience_s=PATIENCE_S)
    recorder = ShadowHandoverEnv(version=version, patience_s=PATIENCE_S)
    brancher = ShadowHandoverEnv(version=version, patience_s=PATIENCE_S)
    statuses = set()
    for k in range(10):
        scenario, seed = short_scenario(k + 10 * version), 100 + k
        release_steps = (35, 75 + k, 115)
        recorder.reset(seed=seed, options={"scenario": scenario})
        recorder.start_recording()
        snapshots = {}
        for step in range(1, max(release_steps) + 1):
            recorder.step(0)
            if step % 20 == 0:
                snapshots[step] = recorder.snapshot(step)
        for release in release_steps:
            expected = full_play(reference, scenario, seed, release)
            start = max(s for s in snapshots if s <= release)
            brancher.reset(seed=seed, options={"scenario": scenario})
            brancher.restore_snapshot(snapshots[start])
            branch, step = [], start
            while True:
                branch.append(brancher.step(1 if step == release else 0))
                step += 1
                if branch[-1][2] or branch[-1][3]:
                    break
            assert_same_steps(expected[start:], branch)
            statuses.add(expected[-1][4]["outcome"]["status"])
    assert {"false_release", "handover"} <= statuses


def test_a_snapshot_is_refused_at_reset_or_without_recording():
    env = ShadowHandoverEnv()
    env.reset(seed=0, options={"scenario": short_scenario(0)})
    env.step(0)
    with pytest.raises(ValueError, match="start_recording"):
        env.snapshot(1)


@pytest.fixture(scope="module")
def recorded():
    """Two labelled episodes of v2 (a pull, then none) and the env that made them."""
    env = replay.recording_env({"patience_s": PATIENCE_S})
    episodes = [replay.record_episode(env, short_scenario(k), seed=7 + k, index=k) for k in (1, 4)]
    for episode in episodes:
        replay.label(env, episode)
    return env, episodes


@pytest.mark.parametrize("mode, window", [("features", 7), ("forces", 7), ("raw", 7), ("raw_changes", 17)])
def test_recorded_observations_equal_the_envs_in_every_mode(recorded, mode, window):
    _, episodes = recorded
    episode = episodes[0]
    env = ShadowHandoverEnv(observation=mode, window=window, patience_s=PATIENCE_S)
    observation, _ = env.reset(seed=episode.seed, options={"scenario": episode.scenario})
    observations = [observation]
    for _ in range(episode.steps):
        observations.append(env.step(0)[0])
    assert np.array_equal(np.array(observations), episode.observations(mode, window))


def test_labels_equal_full_plays_at_every_step_of_a_slice(recorded):
    """Every tenth step of the recorded episodes and both sides of every change of the labels:
    the label's status and reward are a full play's."""
    env, episodes = recorded
    reference = ShadowHandoverEnv(patience_s=PATIENCE_S)
    seen = set()
    for episode in episodes:
        changes = np.flatnonzero(episode.labels.status[1:] != episode.labels.status[:-1])
        for k in sorted(set(range(0, episode.steps, 10)) | set(changes) | set(changes + 1)):
            last = full_play(reference, Scenario.from_dict(episode.scenario), episode.seed, k)[-1]
            status = "truncated" if last[3] else last[4]["outcome"]["status"]
            assert (episode.labels.status[k], episode.labels.reward[k]) == (status, last[1]), k
            seen.add(status)
    assert {"false_release", "handover", "drop"} <= seen


def test_a_branch_plays_fewer_steps_than_the_full_play(recorded):
    env, episodes = recorded
    episode = episodes[0]
    k = episode.steps - 3
    branch = replay.play_release(env, episode, k)
    assert branch.played_steps < branch.steps - k + replay.DEFAULT_STRIDE
    with pytest.raises(ValueError, match="release step"):
        replay.play_release(env, episode, episode.steps)


def test_a_dataset_round_trips_through_its_file(recorded, tmp_path):
    env, episodes = recorded
    dataset = replay.Dataset(replay.physics_kwargs({"patience_s": PATIENCE_S}), replay.DEFAULT_STRIDE, episodes)
    size = recording_file.save(dataset, tmp_path / "d.h5")
    loaded = recording_file.load(tmp_path / "d.h5")
    assert size > 0 and loaded.env_kwargs == dataset.env_kwargs
    assert np.array_equal(loaded.episodes[0].observations(), episodes[0].observations())
    assert list(loaded.episodes[1].labels.status) == list(episodes[1].labels.status)
    for k in (0, 1):  # a release from a snapshot read back from the file plays as from the recorded one
        step = max(loaded.episodes[k].snapshots) + 1
        assert loaded.episodes[k].snapshots == episodes[k].snapshots
        assert replay.play_release(env, loaded.episodes[k], step) == replay.play_release(env, episodes[k], step)
    with pytest.raises(ValueError, match="window"):
        replay.physics_kwargs({"render_mode": "rgb_array"})


def fixed_step_policy(release_step):
    return lambda k, observation: int(k == release_step)


def load_change_policy(threshold):
    """Release at the first observation whose load change Δᴮf_L exceeds ``threshold`` (scaled)."""
    from handover_gym.observations import LOAD_CHANGE

    return lambda k, observation: int(observation[LOAD_CHANGE] > threshold)


def episode_return(env, policy, reset_kwargs):
    observation, _ = env.reset(**reset_kwargs)
    total, k = 0.0, 0
    while True:
        observation, reward, terminated, truncated, _ = env.step(policy(k, observation))
        total += reward
        k += 1
        if terminated or truncated:
            return total


@pytest.fixture(scope="module")
def dataset(recorded):
    _, episodes = recorded
    return replay.Dataset(replay.physics_kwargs({"patience_s": PATIENCE_S}), replay.DEFAULT_STRIDE, episodes)


def test_the_replay_env_returns_what_the_real_env_returns_for_the_same_policy(dataset):
    import gymnasium as gym

    from handover_gym.replay.env import ReplayHandoverEnv

    real = ShadowHandoverEnv(patience_s=PATIENCE_S)
    replayed = gym.make("handover_gym/ReplayHandover-v0", dataset=dataset)
    assert isinstance(replayed.unwrapped, ReplayHandoverEnv)
    policies = [fixed_step_policy(s) for s in (3, 60, 80, 95, 10**6)] + [load_change_policy(t) for t in (0.02, 0.1)]
    returns = set()
    for index, episode in enumerate(dataset.episodes):
        for policy in policies:
            expected = episode_return(real, policy, {"seed": episode.seed, "options": {"scenario": episode.scenario}})
            assert episode_return(replayed, policy, {"options": {"episode": index}}) == expected
            returns.add(expected)
    assert len(returns) >= 3  # handovers at several latencies, failures, held
    with pytest.raises(ValueError, match="episode"):
        replayed.reset(options={"episode": 2})


RELEASE_PROBABILITY = np.array([0.0, 0.0, 0.01, 0.02, 0.05, 0.1])  # per env and step: two envs hold to the end


def test_the_vector_replay_env_steps_each_env_as_the_single_env(dataset):
    from handover_gym.replay.env import ReplayHandoverEnv, ReplayVectorEnv

    vector = ReplayVectorEnv(dataset, num_envs=6, seed=3)
    single = ReplayHandoverEnv(dataset)
    observations = vector.reset()
    rng = np.random.default_rng(0)
    # per env: its episode's actions so far, replayed on the single env when the episode ends
    episodes, actions, totals = vector.episode.copy(), [[] for _ in range(6)], np.zeros(6)
    checked = ends_held = 0
    for _ in range(400):
        act = (rng.random(6) < RELEASE_PROBABILITY).astype(np.int64)
        for i in range(6):
            actions[i].append(int(act[i]))
        observations, rewards, terminated, truncated, _ = vector.step(act)
        totals += rewards
        for i in np.flatnonzero(terminated | truncated):
            replayed = iter(actions[i])
            assert episode_return(single, lambda k, o: next(replayed), {"options": {"episode": int(episodes[i])}}) \
                == totals[i]
            checked += 1
            ends_held += not any(actions[i])
            actions[i], totals[i], episodes[i] = [], 0.0, vector.episode[i]
        for i in range(6):
            k = vector.k[i]
            assert np.array_equal(observations[i], dataset.episodes[vector.episode[i]].observations()[k])
    assert checked >= 6 and ends_held >= 2
    with pytest.raises(ValueError, match="actions"):
        vector.step(np.full(6, 0.5))


def test_the_sb3_replay_vec_env_ends_episodes_as_sb3_expects(dataset):
    from train.replay_vec_env import ReplaySB3VecEnv

    env = ReplaySB3VecEnv(dataset, num_envs=4, seed=1)
    env.seed(5)
    observations = env.reset()
    assert observations.shape == (4, 31)
    ended = 0
    for _ in range(300):
        observations, rewards, dones, infos = env.step(np.array([0, 0, 1, 0]))
        for i in np.flatnonzero(dones):
            assert infos[i]["TimeLimit.truncated"] is False and infos[i]["terminal_observation"].shape == (31,)
            ended += 1
        assert all(infos[i] == {} for i in np.flatnonzero(~dones))
    assert ended >= 300 + 2  # env 2 releases at every step; envs 0, 1, 3 reach their recorded end


def test_record_refuses_bad_arguments_naming_them():
    from eval.recording import record_command

    with pytest.raises(ValueError, match="exactly one of suite or episodes"):
        record_command("x.h5", suite="paper", episodes=3)
    with pytest.raises(ValueError, match="episodes must be an integer >= 1"):
        record_command("x.h5", episodes=0)
    with pytest.raises(ValueError, match="stride must be an integer >= 1"):
        record_command("x.h5", suite="paper", stride=0)
