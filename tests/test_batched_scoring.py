"""Stateless policies scored over a whole recorded episode in one batched pass:
the scores and decisions are the per-step path's bit for bit (``train.batch_invariant``), and the
harness's records by replay are the full play's."""

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch

from eval.harness import ReplayRunner, _EpisodeRunner, observation_kwargs, release_step
from eval.policies import make_policy
from handover_gym import replay
from handover_gym.suites import load_suite
from test_replay import short_scenario
from train.batch_invariant import linear

STATELESS_AGENTS = ["ppo", "dqn", "classifier"]  # the shipped agents that act on the observation alone


# the v2 agents trained on recordings (features): fixed agents for the tests of a mechanism
REFERENCE_AGENTS = Path(__file__).resolve().parents[1] / "docs" / "comparison" / "replay" / "agents"


def seen_by(policy, episode):
    """The episode's observations as ``policy`` sees them (an agent's own mode and window)."""
    seen = observation_kwargs(policy, {})
    return episode.observations(seen["observation"], seen["window"])


@pytest.fixture(scope="module")
def recorded():
    """``test``'s episode 0 (seed 0) recorded never releasing: each of ``STATELESS_AGENTS`` releases in it."""
    env = replay.recording_env({})
    return replay.record_episode(env, load_suite("test")[0], 0, 0)


def test_linear_sums_each_output_in_the_documented_order():
    """``linear`` is bias + x_0 w_0 + x_1 w_1 + ..., each operation rounded once (the same sum as
    numpy operations), and a row's output is the same alone as in a batch.  Kills: fastmath
    (reassociated or fused sums), another order of the inputs."""
    rng = np.random.default_rng(0)
    x, weight_t, bias = rng.standard_normal((300, 124)), rng.standard_normal((124, 64)), rng.standard_normal(64)
    batch = linear(x, weight_t, bias)
    for n in (0, 1, 299):
        expected = bias.copy()
        for j in range(124):
            expected = expected + x[n, j] * weight_t[j]
        assert np.array_equal(batch[n], expected)
        assert np.array_equal(linear(x[n:n + 1], weight_t, bias)[0], expected)


def per_step_scores(policy, observations):
    """The policy's score of each observation, one at a time after ``reset`` (the path ``act`` takes)."""
    policy.reset()
    score = policy.probability if policy.name == "classifier" else policy.release_score
    return np.array([score(o) for o in observations])


def torch_scores(policy, observations):
    """The same scores by the model's torch modules (a batch: within float rounding only)."""
    from train.classifier import stacked_frames

    rows = observations.astype(np.float32).reshape(len(observations), -1)  # a window mode's observation, flattened
    x = torch.from_numpy(rows if policy.frames == 1 else stacked_frames(rows, policy.frames))
    with torch.no_grad():
        if policy.name == "classifier":
            standardized = (x - torch.from_numpy(policy.mean)) / torch.from_numpy(policy.std)
            return torch.sigmoid(policy.net(standardized))[:, 0].numpy()
        torch_policy = policy.model.policy
        if hasattr(torch_policy, "q_net"):
            q = torch_policy.q_net(x)
        elif hasattr(torch_policy, "quantile_net"):
            q = torch_policy.quantile_net(x).mean(dim=1)
        elif hasattr(torch_policy, "action_logits"):  # the asymmetric critic's actor
            return torch.softmax(torch_policy.action_logits(x), 1)[:, 1].numpy()
        else:
            return torch_policy.get_distribution(x).distribution.probs[:, 1].numpy()
        return (q[:, 1] - q[:, 0]).numpy()


@pytest.mark.parametrize("name", STATELESS_AGENTS)
def test_batch_scores_and_decisions_equal_the_per_step_ones_bit_for_bit(recorded, name):
    """Every shipped stateless agent on a whole recorded episode: ``release_scores`` /
    ``probabilities`` (one pass) equal the one-at-a-time scores exactly, ``actions_over`` equals
    ``act`` step by step, the agent releases in it, and the scores are the torch model's (rounding
    aside).  Kills: the per-step path through torch (or any BLAS product), a frame stack off by one,
    the classifier's confirmation miscounted, a layer or standardisation left out."""
    policy = make_policy(name)
    observations = seen_by(policy, recorded)[:recorded.steps]
    batched = policy.probabilities(observations) if name == "classifier" else policy.release_scores(observations)
    assert np.array_equal(batched, per_step_scores(policy, observations))
    policy.reset()
    acted = np.array([policy.act(o) for o in observations])
    assert np.array_equal(policy.actions_over(observations), acted)
    assert acted.any()
    np.testing.assert_allclose(batched, torch_scores(policy, observations), rtol=1e-5, atol=1e-6)


def test_a_qr_dqn_agent_scores_alike_in_a_batch_and_step_by_step(recorded):
    """QR-DQN (none shipped: an untrained one on the stacked features, standardised as training
    does): its Q-gap, the mean over quantiles, equal in a batch and one at a time, and the torch
    model's.  Kills: the quantiles' mean taken over the wrong axis, left out."""
    from sb3_contrib import QRDQN

    from train.agent_policy import AgentPolicy
    from train.normalize import Standardize

    observations = recorded.observations()[:recorded.steps]
    space = gym.spaces.Box(-np.inf, np.inf, (4 * observations.shape[1],), np.float32)
    mean, std = observations.mean(0).tolist() * 4, (observations.std(0) + 1e-6).tolist() * 4

    class Spaces(gym.Env):
        observation_space, action_space = space, gym.spaces.Discrete(2)

    torch.manual_seed(0)
    model = QRDQN("MlpPolicy", Spaces(), buffer_size=1, policy_kwargs={"features_extractor_class": Standardize, "n_quantiles": 7,
                                                        "features_extractor_kwargs": {"mean": mean, "std": std}})
    policy = AgentPolicy(model, "qr-dqn")
    batched = policy.release_scores(observations)
    assert np.array_equal(batched, per_step_scores(policy, observations))
    np.testing.assert_allclose(batched, torch_scores(policy, observations), rtol=1e-5, atol=1e-6)


def test_a_window_mode_agent_scores_alike_in_a_batch_and_step_by_step(recorded):
    """A PPO on the ``forces`` window (25 samples, unstacked; the ablation's forces history),
    standardised by ``recorded_statistics``: the window's rows are flattened as the torch
    extractor flattens them, batched and one at a time alike, and equal to the torch model's.
    Kills: the batch path's rows left unflattened, the statistics of another layout."""
    from stable_baselines3 import PPO

    from train.agent_policy import AgentPolicy
    from train.normalize import Standardize, recorded_statistics

    observations = recorded.observations("forces", 25)[:recorded.steps]
    mean, std = recorded_statistics([recorded], 1, "forces", 25)
    assert len(mean) == 25 * 18

    class Spaces(gym.Env):
        observation_space = gym.spaces.Box(-np.inf, np.inf, (25, 18), np.float32)
        action_space = gym.spaces.Discrete(2)

    torch.manual_seed(0)
    model = PPO("MlpPolicy", Spaces(), policy_kwargs={"features_extractor_class": Standardize,
                                                      "features_extractor_kwargs": {"mean": mean, "std": std}})
    policy = AgentPolicy(model, "ppo")
    batched = policy.release_scores(observations)
    assert np.array_equal(batched, per_step_scores(policy, observations))
    x = torch.from_numpy(observations.astype(np.float32))
    with torch.no_grad():
        reference = model.policy.get_distribution(x).distribution.probs[:, 1].numpy()
    np.testing.assert_allclose(batched, reference, rtol=1e-5, atol=1e-6)


class StepByStep:
    """A policy's per-step path only: ``reset`` and ``act``, no batched pass."""

    def __init__(self, policy):
        self.policy, self.name = policy, policy.name
        self.reset, self.act = policy.reset, policy.act


def test_the_harness_by_replay_gives_the_full_play_records(recorded):
    """``release_step`` in one batched pass finds the per-step path's release, and the replay
    runner's records (every field but wall time) are ``play_episode``'s full plays, each agent
    releasing.  Kills: ``release_step`` reading the batch off by one observation or ignoring it."""
    for name in STATELESS_AGENTS:
        policy = make_policy(name)
        observations = seen_by(policy, recorded)
        assert policy.batchable
        assert release_step(policy, observations) == release_step(StepByStep(policy), observations) is not None
    scenario = load_suite("test")[0]
    replayed = ReplayRunner({}, None, STATELESS_AGENTS)((STATELESS_AGENTS, 0, scenario, 0))
    full = _EpisodeRunner({}, None, STATELESS_AGENTS)
    for record in replayed:
        played = full((record["policy"], 0, scenario, 0))
        assert record["release_time_s"] is not None
        assert {k: v for k, v in record.items() if k != "wall_s"} == {k: v for k, v in played.items() if k != "wall_s"}


def test_an_agent_is_played_on_the_observation_its_decision_file_names(recorded, tmp_path):
    """An agent whose decision file says it sees the features over a 10-sample window is played on
    them by both harness paths (replay and full play, the same records), not on the env's default
    window; a decision file naming an unknown mode is refused naming the file.  Kills: the harness
    feeding every policy the env's own observation (a window-25 agent has the window-5 shape)."""
    import json
    import shutil

    from train.agent_policy import make_agent

    reference = REFERENCE_AGENTS / "ppo.zip"  # an agent of the features whose release moves with the window
    shutil.copyfile(reference, tmp_path / "ppo.zip")
    decision = json.loads(reference.with_suffix(".decision.json").read_text())
    (tmp_path / "ppo.decision.json").write_text(json.dumps({**decision, "observation": {"observation": "features",
                                                                                        "window": 10}}))
    name = f"ppo:{tmp_path / 'ppo.zip'}"
    policy = make_agent(name)
    assert policy.observation_kwargs == {"observation": "features", "window": 10}
    scenario = load_suite("test")[0]
    [replayed] = ReplayRunner({}, None, [name])(([name], 0, scenario, 0))
    played = _EpisodeRunner({}, None, [name])((name, 0, scenario, 0))
    assert {k: v for k, v in replayed.items() if k != "wall_s"} == {k: v for k, v in played.items() if k != "wall_s"}
    # the window matters to this agent: on the default window it releases elsewhere
    assert release_step(policy, recorded.observations("features", 10)) != release_step(policy, recorded.observations())
    default_name = f"ppo:{reference}"
    [default] = ReplayRunner({}, None, [default_name])(([default_name], 0, scenario, 0))
    assert replayed["release_time_s"] != default["release_time_s"]
    (tmp_path / "ppo.decision.json").write_text(json.dumps({**decision, "observation": {"observation": "pixels",
                                                                                        "window": 10}}))
    with pytest.raises(ValueError, match="ppo.decision.json: not a decision file .observation must be"):
        make_agent(name)
    (tmp_path / "ppo.decision.json").write_text(json.dumps({**decision, "observation": {"observation": "raw_changes",
                                                                                        "window": 10}}))
    with pytest.raises(ValueError, match=r"ppo.decision.json: not a decision file .window must be an integer in \[17"):
        make_agent(name)  # a window its mode does not take, refused when the file is read


class ActsTwo:
    """A careless policy: action 2, which the env refuses."""

    name = "acts-two"

    def reset(self):
        pass

    def act(self, observation):
        return 2


def test_labelled_records_read_an_action_by_the_envs_rule(monkeypatch):
    """``eval.labelled`` refuses an action the env refuses (2 is neither hold nor release), as a
    play would, instead of taking any truthy action as a release."""
    import eval.labelled as labelled

    dataset = replay.record([short_scenario(0)], [20])
    monkeypatch.setattr(labelled, "make_policy", lambda name: ActsTwo())
    with pytest.raises(ValueError, match="action must be 0 \\(hold\\) or 1 \\(release\\), got 2"):
        labelled.labelled_records(dataset.episodes, "acts-two")


def test_recurrent_ppo_steps_its_lstm_as_sb3_does_within_float_rounding(recorded):
    """``RecurrentActor`` (the shipped RecurrentPPO's LSTM in ``train.batch_invariant``'s float64
    arithmetic) against SB3's torch modules (float32) stepped over a recorded episode: pi(release)
    within 1e-6, and the same decisions at the shipped threshold.  Kills: a gate order other than
    torch's (i, f, g, o), the cell state not carried, the features not standardised."""
    policy = make_policy(f"recurrent-ppo:{REFERENCE_AGENTS / 'recurrent-ppo.zip'}")
    observations = recorded.observations()[:recorded.steps]
    mine = per_step_scores(policy, observations)
    torch_policy = policy.model.policy
    zeros = torch.zeros(torch_policy.lstm_hidden_state_shape)
    state, theirs = (zeros, zeros), []
    with torch.no_grad():
        for k, observation in enumerate(observations):
            distribution, state = torch_policy.get_distribution(torch.from_numpy(observation[None]), state,
                                                                torch.tensor([1.0 if k == 0 else 0.0]))
            theirs.append(float(distribution.distribution.probs[0, 1]))
    np.testing.assert_allclose(mine, theirs, rtol=0, atol=1e-6)
    assert ((mine > policy.threshold) == (np.array(theirs) > policy.threshold)).all()
    assert (mine > policy.threshold).any()  # it releases in this episode: the decisions are a real check
