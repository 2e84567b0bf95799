"""The learned-agent layer: training, resuming, the adapter, selection on validation only, the
classifier and the learning-curve figures (each test a few seconds: a few hundred env steps)."""

import json
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from handover_gym.env import ShadowHandoverEnv
from handover_gym.suites import load_suite
from train import ENV_ID
from train.agent_policy import AgentPolicy, load_model, make_agent
from train.selection import evaluate_on_validation, validation_scenarios
from train.training_run import CONFIG_DIR, CONFIG_FILES, load_config, train_one_run

TINY = {  # a few hundred steps on one worker (PPO keeps two envs: a worker stepping a block)
    "ppo": {"n_envs": 2, "n_steps": 128, "batch_size": 64, "n_epochs": 1},
    "dqn": {"n_envs": 1, "learning_starts": 50, "buffer_size": 2000, "train_freq": 4, "target_update_interval": 100},
    "recurrent-ppo": {"n_envs": 1, "n_steps": 128, "batch_size": 64, "n_epochs": 1},
}
TINY_SETTINGS = {"eval_freq": 1000, "eval_episodes": 1, "checkpoint_freq": 200, "n_workers": 1, "eval_workers": 1}


def tiny_config(algo: str, tmp_path: Path, **settings) -> Path:
    """The algorithm's config made tiny; ``settings`` override ``handover_train`` keys."""
    data = yaml.safe_load((CONFIG_DIR / CONFIG_FILES[algo]).read_text())
    data[ENV_ID].update(TINY[algo])
    data["handover_train"].update(TINY_SETTINGS | settings)
    path = tmp_path / f"{algo}.yml"
    path.write_text(yaml.safe_dump(data))
    return path


def episode_observations(steps: int, seed: int = 3) -> list[np.ndarray]:
    env = ShadowHandoverEnv()
    observation, _ = env.reset(seed=seed)
    observations = [observation]
    for _ in range(steps - 1):
        observation, *_ = env.step(0)
        observations.append(observation)
    return observations


class _Runs(dict):
    """Each algorithm trained 300 steps on first use: {algo: run directory}."""

    def __init__(self, factory):
        super().__init__()
        self.factory = factory

    def __missing__(self, name):
        algo = name.removesuffix("-symmetric")  # "ppo-symmetric": PPO without the asymmetric critic
        settings = {"asymmetric_critic": False} if name.endswith("-symmetric") else {}
        root = self.factory.mktemp(name)
        info = train_one_run(algo, 0, 300, root / "run", tiny_config(algo, root, eval_workers=2, normalize_episodes=1,
                                                             **settings))  # through the pool
        assert info["steps"] >= 300
        self[name] = root / "run"
        return self[name]


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    return _Runs(tmp_path_factory)


@pytest.mark.parametrize("algo", list(TINY))
def test_each_algorithm_trains_and_saves(trained, algo):
    run = trained[algo]
    for name in ("final.zip", "best.zip", "train.json", "evaluations.jsonl"):
        assert (run / name).exists(), name
    log = [json.loads(line) for line in (run / "evaluations.jsonl").read_text().splitlines()]
    assert len(log) == 1 and log[0]["timesteps"] >= 300 and log[0]["episodes"] == 1  # the closing evaluation
    policy = AgentPolicy(load_model(algo, run / "final.zip"), algo)  # the model that evaluation scored
    played_here = evaluate_on_validation(policy.reset, policy.act, 1)
    assert {key: log[0][key] for key in played_here} == played_here
    assert len(list((run / "checkpoints").glob("model_*_steps.zip"))) == 1  # older ones pruned
    assert "time/total_timesteps" in (run / "sb3-logs" / "from-0" / "progress.csv").read_text()  # SB3's logger


def test_release_prior_starts_the_policy_cautious(tmp_path):
    from train.training_run import build_model, make_vec_env_for

    # the plain observation (the asymmetric critic's PPO has the same action head: train.critic)
    hyperparams, settings = load_config("ppo", tiny_config("ppo", tmp_path, asymmetric_critic=False, normalize_episodes=1))
    hyperparams["n_envs"] = 1
    env = make_vec_env_for(hyperparams, 0)
    model = build_model("ppo", hyperparams, settings, env, 0)
    obs = torch.as_tensor(np.stack([np.tile(o, 4) for o in episode_observations(20)]))
    p_release = model.policy.get_distribution(obs).distribution.probs[:, 1].detach().numpy()
    assert np.allclose(p_release, settings["release_prior"], rtol=0.2)
    env.close()


def _sb3_stacked(observations: list[np.ndarray], frames: int) -> list[np.ndarray]:
    """The observations as SB3's VecFrameStack stacks them for one env (no episode end)."""
    from gymnasium import spaces
    from stable_baselines3.common.vec_env.stacked_observations import StackedObservations

    stacker = StackedObservations(1, frames, spaces.Box(-np.inf, np.inf, (31,), np.float32))
    stacked = [stacker.reset(observations[0][None])[0].copy()]
    for o in observations[1:]:
        stacked.append(stacker.update(o[None], np.array([False]), [{}])[0][0].copy())
    return stacked


@pytest.mark.parametrize("algo", ["ppo", "dqn"])
def test_saved_agent_loads_without_env_and_acts_as_model_predict(trained, algo, tmp_path):
    # the asymmetric critic's PPO: tests/test_rl_setup.py (its model takes privileged inputs too)
    model = load_model(algo, trained[f"{algo}-symmetric" if algo == "ppo" else algo] / "final.zip")
    observations = episode_observations(60)
    stacked = _sb3_stacked(observations, 4)
    # move the decision boundary into the widest step between the sorted states' gaps in their middle
    # half, so that both actions occur and no state sits on it: the agent scores in float64
    # (train.batch_invariant), SB3 in float32, so a state within rounding of the boundary (the
    # median itself, before) could go either way
    with torch.no_grad():
        x = torch.as_tensor(np.stack(stacked))
        if algo == "ppo":
            head = model.policy.action_net
            scores = model.policy.get_distribution(x).distribution.logits
        else:
            head = model.policy.q_net.q_net[-1]
            scores = model.policy.q_net(x)
        gaps = np.sort((scores[:, 1] - scores[:, 0]).numpy().astype(np.float64))
        lo, hi = len(gaps) // 4, 3 * len(gaps) // 4
        step = lo + int(np.argmax(gaps[lo:hi] - gaps[lo - 1:hi - 1]))
        assert gaps[step] - gaps[step - 1] > 1e-4  # a margin far above float32 rounding
        head.bias[1] -= float((gaps[step - 1] + gaps[step]) / 2)
    model.save(tmp_path / "agent.zip")
    expected = [int(model.predict(s, deterministic=True)[0]) for s in stacked]
    assert 0 < sum(expected) < len(expected)
    agent = make_agent(f"{algo}:{tmp_path / 'agent.zip'}")
    assert agent.name == f"{algo}:{tmp_path / 'agent.zip'}"
    for _ in range(2):  # and again after a reset: the frame stack starts afresh
        agent.reset()
        assert [agent.act(o) for o in observations] == expected


def test_recurrent_state_is_reset_per_episode(trained):
    policy = AgentPolicy(load_model("recurrent-ppo", trained["recurrent-ppo"] / "final.zip"), "recurrent-ppo")
    first, second = episode_observations(40, seed=3), episode_observations(40, seed=4)
    fresh = AgentPolicy(policy.model, "fresh")
    for o in second[:5]:
        fresh.act(o)
    for o in first:
        policy.act(o)
    carried = tuple(np.copy(s) for s in policy.state)  # (hidden, cell) of the LSTM
    policy.reset()
    for o in second[:5]:
        policy.act(o)
    for mine, theirs in zip(policy.state, fresh.state):
        np.testing.assert_array_equal(mine, theirs)
    # the check is sensitive: carrying the first episode's state over would give another state
    stale = AgentPolicy(policy.model, "stale")
    stale.state = carried
    for o in second[:5]:
        stale.act(o)
    assert not np.allclose(stale.state[0], fresh.state[0])


def test_resume_continues_from_the_last_checkpoint_with_the_replay_buffer(trained, tmp_path):
    import shutil

    run = tmp_path / "dqn"
    shutil.copytree(trained["dqn"], run)
    info = train_one_run("dqn", 0, 500, run, tiny_config("dqn", tmp_path))
    assert info["resumed_from"] == "model_300_steps.zip" and info["steps"] >= 500
    log = [json.loads(line)["timesteps"] for line in (run / "evaluations.jsonl").read_text().splitlines()]
    assert log == sorted(log) and len(log) == len(set(log)) and log[-1] >= 500
    model = load_model("dqn", run / "checkpoints" / f"model_{info['steps']}_steps.zip")
    model.load_replay_buffer(run / "checkpoints" / f"replay_buffer_{info['steps']}_steps.pkl")
    assert model.replay_buffer.size() == info["steps"]  # the 300 steps before the kill are kept


def test_selection_reads_only_the_validation_suites():
    assert len(validation_scenarios(episodes=3)) == 3
    assert validation_scenarios("validation-gentle", 2) == load_suite("validation-gentle")[:2]
    for other in ("test", "paper", "holdout-objects", "noise-stress", "receivers", "unintended-grasps", "gentle-pulls"):
        with pytest.raises(ValueError, match=r"only \['validation', 'validation-gentle'\]"):
            validation_scenarios(other)
        with pytest.raises(ValueError, match=r"only \['validation', 'validation-gentle'\]"):
            evaluate_on_validation(lambda: None, lambda o: 0, 1, suite=other)


def test_validation_pool_plays_the_statuses_this_process_plays_for_each_model_it_is_given():
    """Episode by episode, in episode order, and again for a second model handed to the same pool
    (here the shipped DQN, then a copy of it whose release Q-value is raised so that it lets go at
    once: the statuses differ, so a pool that kept the first model would be caught)."""
    import torch

    from train.agent_policy import shipped_path
    from train.episodes import summarize_outcomes
    from train.selection import ValidationPool, validation_outcomes

    first = load_model("dqn", shipped_path("dqn"))
    eager = load_model("dqn", shipped_path("dqn"))
    with torch.no_grad():
        eager.policy.q_net.q_net[-1].bias[1] += 100.0
    episodes, played = 9, {}  # v2's validation: the first 9 end in three statuses (6: two)
    with ValidationPool("dqn", episodes, {}, workers=2) as pool:
        for name, model in (("shipped", first), ("eager", eager)):
            policy = AgentPolicy(model, "dqn")
            played[name] = validation_outcomes(policy.reset, policy.act, episodes)
            assert pool.outcomes(model) == played[name]
            assert pool.evaluate(model) == summarize_outcomes(played[name])
    assert len({status for status, _ in played["shipped"]}) >= 3  # the episodes end differently: their order is checked
    assert played["eager"] != played["shipped"]


def test_selection_scores_the_statuses_of_the_suite_episodes():
    """Never releasing: a ``held`` for each episode without a pull (the fifth; the first four pull),
    a ``missed_handover`` for each pull, and ``held`` counts as a success."""
    episodes = 5
    pulls = [s.pull is not None for s in load_suite("validation")[:episodes]]
    assert 0 < sum(pulls) < episodes  # both kinds of episode: neither count can pass as 0 == 0
    result = evaluate_on_validation(lambda: None, lambda o: 0, episodes)
    assert result["statuses"] == {"held": episodes - sum(pulls), "missed_handover": sum(pulls)}
    assert result["success_rate"] == pytest.approx((episodes - sum(pulls)) / episodes)


def test_smoke_trained_agent_plays_paper_episodes_through_the_harness(trained, tmp_path):
    from eval.harness import evaluate

    name = f"ppo:{trained['ppo'] / 'best.zip'}"
    summary = evaluate(load_suite("paper")[:2], [name], tmp_path, workers=1, progress=False)
    assert summary[name]["episodes"] == 2


def test_classifier_round_trip_and_label(tmp_path):
    from train.classifier import ClassifierPolicy, collect, fit, release_is_right

    assert release_is_right({"receiver_can_carry": True}) and not release_is_right({"receiver_can_carry": False})
    inputs, labels = collect(2)
    assert inputs.shape == (len(labels), 4 * 31) and 0 < labels.mean() < 1
    net, mean, std = fit(inputs[:300], labels[:300])
    policy = ClassifierPolicy(net, mean, std, 4, 0.5)
    policy.save(tmp_path / "classifier.pt", {})
    loaded = ClassifierPolicy.load(tmp_path / "classifier.pt")
    observations = episode_observations(30)
    policy.reset(), loaded.reset()
    assert [policy.probability(o) for o in observations] == [loaded.probability(o) for o in observations]


def test_classifier_rule_selection_by_replay_equals_playing_each_rule():
    from train.classifier import select_rule

    policy = make_agent("classifier")
    rules = [(0.9, 1), (0.9, 8), (0.999, 1), (0.999, 5)]
    scores = select_rule(policy, 4, thresholds=(0.9, 0.999), confirms=(1, 5, 8))
    for threshold, confirm in rules:
        policy.threshold, policy.confirm = threshold, confirm
        played = evaluate_on_validation(policy.reset, policy.act, 4, policy.observation_kwargs, play_mode="full")
        assert scores[threshold, confirm]["statuses"] == played["statuses"], (threshold, confirm)
        assert scores[threshold, confirm]["success_rate"] == played["success_rate"]
        assert scores[threshold, confirm]["objective"] == played["objective"]  # the latencies too
        assert scores[threshold, confirm]["false_release_rate"] == played["statuses"].get("false_release", 0) / 4
    assert len({str(scores[r]["statuses"]) for r in rules}) > 1  # the rules differ on these episodes


def test_classifier_confirms_a_release_over_consecutive_samples():
    from train.classifier import ReleaseAtStep, first_release

    p = np.array([0.2, 0.95, 0.3, 0.95, 0.96, 0.97, 0.1])
    assert [first_release(p, 0.9, c) for c in (1, 2, 3, 4)] == [1, 4, 5, None]
    schedule = ReleaseAtStep(5)  # the replay releases at the call first_release names
    schedule.reset()
    assert [schedule.act(None) for _ in p] == [0, 0, 0, 0, 0, 1, 1]
    policy = make_agent("classifier")
    values = iter(p)
    policy.probability = lambda observation: next(values)  # the rule alone, on these probabilities
    policy.threshold, policy.confirm = 0.9, 3
    policy.reset()
    assert [policy.act(None) for _ in p] == [0, 0, 0, 0, 0, 1, 0]


def test_shipped_agents_play_paper_episodes_by_name(tmp_path):
    from eval.harness import evaluate
    from eval.policies import POLICIES
    from train.agent_policy import AGENTS, shipped_path

    shipped = [name for name in AGENTS if shipped_path(name).exists()]
    assert shipped and set(AGENTS) <= set(POLICIES)
    summary = evaluate(load_suite("paper")[:2], shipped, tmp_path, workers=1, progress=False)
    assert all(summary[name]["episodes"] == 2 for name in shipped)


def test_seed_lists_are_checked():
    from train.training_run import parse_seeds

    assert parse_seeds("0,1,2") == [0, 1, 2]
    for bad in ("", "0,0", "a,1"):
        with pytest.raises(ValueError, match="seeds"):
            parse_seeds(bad)


def test_seeds_as_ray_tasks_train_the_same_models_as_one_after_the_other(tmp_path):
    """``--seeds 0,1 --backend ray``: each seed a Ray task; the same PPO models as the local runs."""
    pytest.importorskip("ray")
    import argparse

    from stable_baselines3 import PPO

    from train.training_run import run

    config = tiny_config("ppo", tmp_path)
    for backend in ("local", "ray"):
        run(argparse.Namespace(algo="ppo", seed=0, seeds="0,1", steps=256, out=tmp_path / backend,
                               config=config, backend=backend, address=None))
    for seed in (0, 1):
        local, ray_run = (PPO.load(tmp_path / b / f"seed-{seed}" / "final.zip", device="cpu") for b in ("local", "ray"))
        for a, b in zip(local.policy.parameters(), ray_run.policy.parameters()):
            assert torch.equal(a, b)
    seed0, seed1 = (PPO.load(tmp_path / "ray" / f"seed-{s}" / "final.zip", device="cpu") for s in (0, 1))
    assert not all(torch.equal(a, b) for a, b in zip(seed0.policy.parameters(), seed1.policy.parameters()))


def test_sweep_space_names_a_bad_key_or_distribution(tmp_path):
    from train.sweep import read_space

    assert read_space(CONFIG_DIR / "ppo_sweep.yml", "ppo")["n_epochs"] == ("choice", [5, 10])
    for text, named in (("lerning_rate: {uniform: [0.1, 0.2]}", "lerning_rate"),
                        ("gamma: {normal: [0.9, 0.1]}", "gamma"), ("gamma: {uniform: [0.9]}", "gamma")):
        (tmp_path / "space.yml").write_text(text)
        with pytest.raises(ValueError, match=named):
            read_space(tmp_path / "space.yml", "ppo")


def test_ray_tune_sweep_keeps_the_trial_best_on_validation(tmp_path):
    """Two trials of a tiny DQN on a local Ray instance whose greedy policies differ by
    construction (the release Q-value started 100 below or above hold's: holds, or releases at
    the first sample): the sweep's best is the trial that scored higher on the validation slice
    (its 5th episode has no pull, so holding scores and releasing at once does not)."""
    pytest.importorskip("ray.tune")
    from train.sweep import SCORE, sweep

    (tmp_path / "space.yml").write_text("release_q_offset: {grid: [-100.0, 100.0]}\n")  # each value once
    config = tiny_config("dqn", tmp_path)
    data = yaml.safe_load(config.read_text())
    data["handover_train"]["eval_episodes"] = 5
    data[ENV_ID]["learning_starts"] = 10_000  # no gradient step in 256: the greedy policies stay as built
    config.write_text(yaml.safe_dump(data))
    result = sweep("dqn", tmp_path / "space.yml", 1, 256, tmp_path / "sweep", base=config)
    scores = {trial["values"]["release_q_offset"]: trial[SCORE] for trial in result["trials"]}
    assert len(scores) == 2 and scores[100.0] > scores[-100.0]  # the trials do differ
    assert result["best"]["values"]["release_q_offset"] == 100.0 and result["best"][SCORE] == scores[100.0]
    best = yaml.safe_load((tmp_path / "sweep" / "best.yml").read_text())
    assert best["handover_train"]["release_q_offset"] == 100.0


class _ReleaseLogEnv:
    """A toy stopping problem: hold (0) or release (1); an episode ends at the release or after
    ``HORIZON`` steps; ``releases`` logs the step of each release (None: held to the end)."""

    HORIZON = 30

    def __new__(cls):
        import gymnasium as gym

        class Env(gym.Env):
            observation_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
            action_space = gym.spaces.Discrete(2)

            def __init__(self):
                self.releases, self.t = [], 0

            def reset(self, seed=None, options=None):
                super().reset(seed=seed)
                self.t = 0
                return np.zeros(1, np.float32), {}

            def step(self, action):
                self.t += 1
                if action == 1:
                    self.releases.append(self.t - 1)
                elif self.t == cls.HORIZON:
                    self.releases.append(None)
                return np.zeros(1, np.float32), 0.0, action == 1 or self.t == cls.HORIZON, False, {}

        return Env()


def _release_steps(max_step: int, release_q_offset: float, seed: int = 0) -> list:
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import DummyVecEnv

    from train.exploration import ReleaseTimeDQN
    from train.training_run import set_release_prior

    vec = DummyVecEnv([_ReleaseLogEnv, _ReleaseLogEnv])
    model = ReleaseTimeDQN("MlpPolicy", vec, release_time_max_step=max_step, learning_starts=10**6, seed=seed,
                           device="cpu")
    set_release_prior(model, "dqn", {"release_prior": 0.01, "release_q_offset": release_q_offset})
    model.set_logger(Logger(folder=None, output_formats=[]))  # no SB3-* folder in /tmp
    model.learn(3000)
    return [step for env in vec.envs for step in env.releases]


def test_release_time_exploration_releases_once_per_episode_at_a_uniform_step():
    steps = _release_steps(max_step=40, release_q_offset=100.0)  # greedy: always hold
    released = [s for s in steps if s is not None]
    assert len(steps) > 90
    assert set(released) <= set(range(_ReleaseLogEnv.HORIZON))
    assert len(set(released)) >= 25  # spread over the horizon, not bunched at the start
    assert abs(np.mean(released) - 14.5) < 3.0  # uniform on 0..29: mean 14.5
    assert 0.15 < steps.count(None) / len(steps) < 0.35  # T >= 30 (10 of 40 values): held to the end
    assert steps == _release_steps(max_step=40, release_q_offset=100.0)  # the same seed, the same draws


def test_release_time_exploration_keeps_the_greedy_release():
    steps = _release_steps(max_step=40, release_q_offset=-100.0)  # greedy: always release
    assert steps and set(steps) == {0}


def test_eval_workers_setting_is_checked(tmp_path):
    data = yaml.safe_load((CONFIG_DIR / "ppo.yml").read_text())
    for bad in (0, -1, 1.5, "two", True):
        data["handover_train"]["eval_workers"] = bad
        path = tmp_path / "bad.yml"
        path.write_text(yaml.safe_dump(data))
        with pytest.raises(ValueError, match="eval_workers"):
            load_config("ppo", path)


def test_exploration_setting_is_checked(tmp_path):
    data = yaml.safe_load((CONFIG_DIR / "dqn_release_time.yml").read_text())
    for bad, algo in (("boltzmann", "dqn"), ("release-time", "ppo")):
        data["handover_train"]["exploration"] = bad
        path = tmp_path / "bad.yml"
        path.write_text(yaml.safe_dump(data))
        with pytest.raises(ValueError, match="exploration"):
            load_config(algo, path)


def test_a_run_that_fails_closes_its_vector_env(monkeypatch, tmp_path):
    """The env's worker processes end with the run, also when the run fails (here: its
    validation pool cannot start)."""
    import train.training_run as train_module

    closed = []

    class RecordedEnv:
        def close(self):
            closed.append(True)

    def pool_that_cannot_start(*args, **kwargs):
        raise RuntimeError("the validation pool could not start")

    monkeypatch.setattr(train_module, "make_vec_env_for", lambda *args, **kwargs: RecordedEnv())
    monkeypatch.setattr(train_module, "build_model", lambda *args, **kwargs: object())
    monkeypatch.setattr(train_module, "eval_workers", lambda settings: 2)
    monkeypatch.setattr(train_module, "ValidationPool", pool_that_cannot_start)
    with pytest.raises(RuntimeError, match="could not start"):
        train_one_run("ppo", 0, 16, tmp_path / "run")
    assert closed == [True]


def test_best_rule_takes_the_best_objective_then_success_then_fewer_false_releases_then_the_first_in_the_grid():
    from train.classifier import best_rule

    def figures(objective, success, false_release):
        return {"objective": objective, "success_rate": success, "false_release_rate": false_release}

    scores = {(0.5, 1): figures(0.6, 0.8, 0.10),
              (0.9, 1): figures(0.6, 0.8, 0.05),
              (0.99, 1): figures(0.5, 0.9, 0.00),  # more success, fewest false releases, but later: worth less
              (0.999, 1): figures(0.6, 0.8, 0.05)}  # a full tie with (0.9, 1)
    assert best_rule(scores) == (0.9, 1)
    assert best_rule({rule: scores[rule] for rule in [(0.999, 1), (0.9, 1)]}) == (0.999, 1)  # grid order


def test_classifier_reset_forgets_the_last_episodes_frames_and_count():
    """After ``reset`` the policy acts on a new episode exactly as a fresh one does: its frame stack
    is empty again (zeros before the episode's start) and no sample is counted above the threshold."""
    first, second = episode_observations(40, seed=3), episode_observations(10, seed=4)
    # a classifier of 4 stacked features frames (v3's reference; the shipped one reads one raw_changes frame)
    stacked = f"classifier:{Path(__file__).resolve().parents[1] / 'docs/comparison/v3/agents/classifier.pt'}"
    used, fresh = make_agent(stacked), make_agent(stacked)
    assert used.frames == 4
    used.threshold = fresh.threshold = 0.0  # every sample above it: the count runs through the episode
    used.confirm = fresh.confirm = 20
    used.reset()
    [used.act(o) for o in first]
    used.reset(), fresh.reset()
    assert [used.probability(o) for o in second] == [fresh.probability(o) for o in second]
    used.reset(), fresh.reset()
    assert [used.act(o) for o in second] == [fresh.act(o) for o in second] == [0] * len(second)
