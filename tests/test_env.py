"""``handover_gym/ShadowHandover-v1``: the API, determinism, outcomes, rendering, bad input."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded

import handover_gym  # noqa: F401  (registers the environment)
from handover_gym.objects import ObjectSpec
from handover_gym.scenarios import PerturbationEvent, Scenario, SensorSpec, paper_protocol
from handover_gym.observations import F_B, F_E, FORCE_SCALE_N
from handover_gym.sensing import OracleForceSource

ENV_ID = "handover_gym/ShadowHandover-v1"


@pytest.fixture(scope="module")
def env():
    env = gym.make(ENV_ID)
    yield env
    env.close()


def run(env, scenario, release_at_s=None, seed=0):
    """Play ``scenario``; release at ``release_at_s``; return (observations, rewards, last info)."""
    obs, info = env.reset(seed=seed, options={"scenario": scenario})
    observations, rewards = [obs], []
    while True:
        action = int(release_at_s is not None and info["time_s"] >= release_at_s)
        obs, reward, terminated, truncated, info = env.step(action)
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            return np.array(observations), rewards, info


def quiet(duration=2.0, **obj):
    return Scenario(ObjectSpec(**obj), (), duration=duration)


def with_pull(pull_start=1.0, duration=3.5):
    return Scenario(ObjectSpec("cube"), (PerturbationEvent("pull", pull_start, 1.0, 4.0),), duration=duration)


@pytest.mark.parametrize("version", [1, 2])
def test_gymnasiums_full_env_checker_passes_on_a_machine_without_a_display(version, monkeypatch):
    """Every check, render included: the checker builds the env in each declared render mode and
    renders it (``rgb_array``, ``depth_array`` with EGL); ``human`` is declared only with a display."""
    from gymnasium.utils.env_checker import check_env

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    env = gym.make(f"handover_gym/ShadowHandover-v{version}").unwrapped
    assert env.metadata["render_modes"] == ["rgb_array", "depth_array"]
    check_env(env)
    monkeypatch.setenv("DISPLAY", ":0")
    assert "human" in gym.make(f"handover_gym/ShadowHandover-v{version}").unwrapped.metadata["render_modes"]


def test_stable_baselines3_env_checker_passes():
    from stable_baselines3.common.env_checker import check_env

    check_env(gym.make(ENV_ID).unwrapped, warn=True)


@pytest.mark.parametrize("mode, shape", [("features", (31,)), ("forces", (5, 18)), ("raw", (5, 3, 20))])
def test_observation_modes(mode, shape):
    env = gym.make(ENV_ID, observation=mode)
    obs, _ = env.reset(seed=0)
    assert obs.shape == shape and obs.dtype == np.float32
    assert env.observation_space.contains(obs)
    obs, *_ = env.step(0)
    assert np.isfinite(obs).all() and np.abs(obs).max() > 0


def test_raw_changes_are_the_newest_raw_sample_and_its_changes_over_the_window():
    """``raw_changes`` with a window of 81: the ``raw`` observation's newest row, then that row
    minus the rows 5, 10, 20, 40 and 80 samples older, at every step (the window's first fill
    included)."""
    changes_env = gym.make(ENV_ID, observation="raw_changes", window=81)
    raw_env = gym.make(ENV_ID, observation="raw", window=81)
    assert changes_env.observation_space.shape == (6, 3, 20)
    changes, _ = changes_env.reset(seed=3)
    raw, _ = raw_env.reset(seed=3)
    for _ in range(120):
        assert np.array_equal(changes[0], raw[-1])
        for row, lag in enumerate((5, 10, 20, 40, 80), start=1):
            assert np.array_equal(changes[row], raw[-1] - raw[-1 - lag])
        changes, *_ = changes_env.step(0)
        raw, *_ = raw_env.step(0)
    assert np.abs(changes[1:]).max() > 0  # the electrodes moved within the window


def test_ground_truth_is_in_info_not_in_the_observation(env):
    """The observation's forces are the BioTac estimate, not the true contact forces (which differ
    from it by the estimator's error); the perturbation in progress is in ``info`` only."""
    scenario = Scenario(ObjectSpec("cube"), (PerturbationEvent("push", 0.1, 0.5, 2.0),), duration=1.0)
    env.reset(seed=0, options={"scenario": scenario})
    for _ in range(30):
        obs, _, _, _, info = env.step(0)
    assert info["active_events"] == ["push"]
    assert info["pull_in_progress"] is False
    world = env.unwrapped._session.world
    true_B = OracleForceSource().measure(world).forces_B
    observed_B = obs[F_B].reshape(3, 3) * FORCE_SCALE_N
    assert np.abs(observed_B - true_B).max() > 0.05  # N: the estimate is not the truth


def test_each_outcome_status_on_purpose(env):
    _, rewards, info = run(env, with_pull(), release_at_s=1.3)
    assert info["outcome"]["status"] == "handover"
    assert info["outcome"]["latency_s"] == pytest.approx(0.3, abs=0.011)
    assert rewards[-1] == pytest.approx(1.0 - 0.5 * info["outcome"]["latency_s"])
    assert not info["outcome"]["object_fell"]

    _, rewards, info = run(env, quiet(), release_at_s=0.5)
    assert info["outcome"]["status"] == "false_release"
    assert info["outcome"]["object_fell"]  # nobody held it: it fell
    assert rewards[-1] == -1.0

    slippery = Scenario(ObjectSpec("cube", friction=0.5), (PerturbationEvent("down", 0.3, 1.0, 10.0),), duration=3.0)
    _, rewards, info = run(env, slippery)
    assert info["outcome"]["status"] == "drop"
    assert info["outcome"]["release_time_s"] is None and rewards[-1] == -1.0

    _, rewards, info = run(env, with_pull(duration=3.5))
    assert info["outcome"]["status"] == "missed_handover"
    assert info["outcome"]["time_s"] == pytest.approx(1.0 + 2.0, abs=0.011)  # pull onset + patience

    _, rewards, info = run(env, quiet(duration=2.0))
    assert info["outcome"]["status"] == "held"
    assert info["outcome"]["time_s"] == pytest.approx(2.0) and rewards[-1] == 1.0
    assert all(r == 0.0 for r in rewards[:-1])


def test_the_scenarios_sensor_drift_reaches_the_observation(env):
    """With the white noise off, the same episode drifts away from its drift-free twin, and five
    times the drift (the ``noise-stress`` suite's) drifts further than the default."""

    def forces_E(drift_scale):
        scenario = Scenario(ObjectSpec("cube"), (), SensorSpec(noise_scale=0.0, drift_scale=drift_scale), duration=1.0)
        observations, _, _ = run(env, scenario)
        return observations[:, F_E] * FORCE_SCALE_N

    no_drift = forces_E(0.0)
    np.testing.assert_array_equal(forces_E(0.0), no_drift)  # with neither noise nor drift: repeatable
    drift_1, drift_5 = (np.abs(forces_E(d) - no_drift).max() for d in (1.0, 5.0))
    assert 0.0 < drift_1 < drift_5


def test_reward_and_patience_arguments():
    reward = {"held": 0.25, "missed_handover": -3.0, "handover": 2.0, "latency_cost_per_s": 1.0}
    env = gym.make(ENV_ID, reward=reward, patience_s=0.5)
    _, rewards, info = run(env, with_pull(pull_start=1.0, duration=3.5))
    assert info["outcome"]["status"] == "missed_handover"
    assert info["outcome"]["time_s"] == pytest.approx(1.0 + 0.5, abs=0.011)  # pull onset + patience_s
    assert rewards[-1] == -3.0
    _, rewards, info = run(env, with_pull(), release_at_s=1.3)
    assert info["outcome"]["status"] == "handover"
    assert rewards[-1] == pytest.approx(2.0 - 1.0 * info["outcome"]["latency_s"])
    _, rewards, _ = run(env, quiet(duration=1.0))
    assert rewards[-1] == 0.25


def test_over_force_ends_the_episode():
    env = gym.make(ENV_ID, force_limit_N=2.5)
    _, _, info = run(env, with_pull())
    assert info["outcome"]["status"] == "over_force"
    assert info["outcome"]["peak_force_N"] > 2.5


def test_same_seed_same_episode_bit_for_bit_also_after_a_long_episode(env):
    scenario = paper_protocol()[2]
    first, _, _ = run(env, scenario, seed=7)
    run(env, paper_protocol()[11], release_at_s=1.0, seed=3)  # something else in between
    second, _, _ = run(env, scenario, seed=7)
    np.testing.assert_array_equal(first, second)
    other, _, _ = run(env, scenario, seed=8)
    assert other.shape != first.shape or not np.array_equal(other, first)


def test_sampled_scenarios_repeat_per_seed(env):
    obs_a, info_a = env.reset(seed=11)
    obs_b, info_b = env.reset(seed=11)
    assert info_a["scenario"] == info_b["scenario"]
    np.testing.assert_array_equal(obs_a, obs_b)


def test_rendered_frame_is_not_blank():
    env = gym.make(ENV_ID, render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    frame = env.render()
    env.close()
    assert frame.shape == (120, 160, 3)
    assert frame.std() > 10  # an image with content, not a uniform colour


@pytest.mark.parametrize("action", [2, -1, 1.0, 0.5, np.array([0, 1]), np.array([1]), "1", None])
def test_invalid_action_is_rejected(env, action):
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(action)


def test_stepping_a_finished_episode_needs_a_reset(env):
    run(env, quiet(duration=0.5))
    with pytest.raises(ResetNeeded):
        env.step(0)
    env.reset(seed=0)
    env.step(0)


@pytest.mark.parametrize("scenario, key", [
    ({"object": {"shape": "cube"}, "events": [], "colour": "red"}, "colour"),
    ({"object": {"shape": "donut"}, "events": []}, "object.shape"),
    ({"object": {"shape": "cube", "size": 1.0}, "events": []}, "object.size"),
    ({"object": {"shape": "cube"}, "events": [{"type": "pull", "start": 1, "duration": 1, "magnitude": 99}]},
     r"events\[0\].magnitude"),
    ({"object": {"shape": "cube"}, "events": [{"type": "push", "start": 1, "duration": 1, "magnitude": 1,
                                               "speed": 3}]}, "speed"),
    ({"object": {"shape": "cube"}, "events": [], "duration": -1}, "duration"),
])
def test_bad_scenario_is_rejected_naming_the_key(env, scenario, key):
    with pytest.raises(ValueError, match=key):
        env.reset(seed=0, options={"scenario": scenario})


@pytest.mark.parametrize("kwargs, key", [({"observation": "pixels"}, "observation"), ({"controller": "pid"}, "controller"),
                                         ({"force_source": "camera"}, "force_source"), ({"window": 1}, "window"),
                                         ({"reward": {"bonus": 1}}, "bonus"), ({"noise_scale": -1}, "noise_scale"),
                                         ({"observation": "raw", "force_source": "oracle"}, "raw"),
                                         ({"observation": "raw_changes", "force_source": "oracle"}, "raw_changes"),
                                         ({"observation": "raw_changes", "window": 16}, "window")])
def test_bad_kwargs_are_rejected_naming_the_key(kwargs, key):
    with pytest.raises(ValueError, match=key):
        gym.make(ENV_ID, **kwargs)


def test_bad_reset_option_is_rejected(env):
    with pytest.raises(ValueError, match="unknown key"):
        env.reset(seed=0, options={"scenery": {}})


def test_unstable_physics_truncates_with_the_reason(env):
    env.reset(seed=0, options={"scenario": quiet()})
    world = env.unwrapped._session.world
    world.data.qvel[world.object_dof_adr] = np.nan
    _, reward, terminated, truncated, info = env.step(0)
    assert truncated and not terminated and reward == 0.0
    assert "BADQVEL" in info["truncation_reason"] or "non-finite" in info["truncation_reason"]


@pytest.mark.parametrize("controller, force_source", [("position", "biotac"), ("effort", "oracle")])
def test_other_controllers_and_force_sources_run(controller, force_source):
    env = gym.make(ENV_ID, controller=controller, force_source=force_source)
    _, _, info = run(env, with_pull(), release_at_s=1.3)
    assert info["outcome"]["status"] == "handover"


def test_video_command_writes_a_clip_releasing_at_the_given_time(tmp_path):
    import json
    import subprocess
    import sys

    import imageio.v2 as imageio

    scenario = tmp_path / "pull.json"
    strong_receiver = PerturbationEvent("pull", 0.2, 1.0, 4.0, grip_time=0.0, grip_capacity=15.0)  # carries at once
    scenario.write_text(json.dumps(Scenario(ObjectSpec("cube"), (strong_receiver,), duration=2.2).to_dict()))
    out = subprocess.run([sys.executable, "-m", "eval.cli", "video", "--scenario", str(scenario),
                          "--out", str(tmp_path / "clip.mp4"), "--release-at", "0.5"],
                         capture_output=True, text=True, check=True)
    outcome = json.loads(out.stdout)["outcome"]
    assert outcome["status"] == "handover"
    assert outcome["release_time_s"] == pytest.approx(0.5, abs=0.011)  # the first sample at or after 0.5 s
    reader = imageio.get_reader(str(tmp_path / "clip.mp4"))
    frames = [frame for _, frame in zip(range(1000), reader)]
    reader.close()
    assert 10 <= len(frames) < 1000 and frames[0].shape == (480, 640, 3)
    assert frames[0].std() > 10
