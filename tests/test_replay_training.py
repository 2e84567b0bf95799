"""Training on recordings: the replay VecEnv's shaping and privileged columns, scores
in one batch, the decided score from labels, the configs, and a run that selects on it."""

import json

import numpy as np
import pytest
import torch
import yaml

from handover_gym import replay

from handover_gym.replay import recording_file
from test_replay import short_scenario
from train import ENV_ID


@pytest.fixture(scope="module")
def dataset():
    """Five labelled short episodes of v2 with the default physics (pulls at several grip times,
    one without a pull)."""
    return replay.record([short_scenario(k) for k in range(5)], [20 + k for k in range(5)])


@pytest.fixture(scope="module")
def validation(tmp_path_factory):
    """The first two validation episodes, recorded with labels (``handover record --suite validation --first 2``)."""
    from eval.recording import record_command

    path = tmp_path_factory.mktemp("validation") / "validation.h5"
    record_command(path, suite="validation", first=2)
    return path


def _episodes_of(env, plain, steps: int, seed: int):
    """Run ``env`` and the unshaped ``plain`` (4 envs each, same dataset) ``steps`` vector steps
    with the same random releases; per finished episode (its drawn index, shaped return, env return)."""
    rng = np.random.default_rng(seed)
    env.seed(seed)
    plain.seed(seed)
    env.reset(), plain.reset()
    shaped, unshaped, episodes = np.zeros(4), np.zeros(4), env.replay.episode.copy()
    finished = []
    for _ in range(steps):
        actions = (rng.random(4) < [0.0, 0.004, 0.01, 0.05]).astype(np.int64)
        _, rewards, dones, _ = env.step(actions)
        _, env_rewards, plain_dones, _ = plain.step(actions)
        assert np.array_equal(dones, plain_dones)
        shaped += rewards
        unshaped += env_rewards
        for i in np.flatnonzero(dones):
            finished.append((int(episodes[i]), shaped[i], unshaped[i]))
            shaped[i] = unshaped[i] = 0.0
            episodes[i] = env.replay.episode[i]
    return finished


@pytest.mark.parametrize("shaping", ["exact", "receiver-can-carry"])
def test_shaped_return_is_the_env_return_minus_the_start_potential(dataset, shaping):
    """Ng et al. with gamma = 1 and Phi(terminal) = 0, on the replay VecEnv: every finished
    episode's shaped return is its env return minus Phi(step 0) of its episode.  Kills: a
    terminal potential other than 0, a term missing at the recorded end or at a release."""
    from train.replay_vec_env import ReplaySB3VecEnv

    env = ReplaySB3VecEnv(dataset, 4, seed=0, shaping=shaping)
    finished = _episodes_of(env, ReplaySB3VecEnv(dataset, 4), 600, seed=1)
    assert len(finished) >= 8 and len({i for i, *_ in finished}) >= 3
    for index, shaped, unshaped in finished:
        start = env.potential(np.array([index]), np.array([0]))[0]
        assert shaped == pytest.approx(unshaped - start, abs=1e-5)


def test_under_the_exact_potential_a_release_earns_zero_and_a_hold_the_change_of_its_label(dataset):
    from train.replay_vec_env import ReplaySB3VecEnv

    env = ReplaySB3VecEnv(dataset, 1, seed=0, shaping="exact")
    env.reset()
    episode = dataset.episodes[int(env.replay.episode[0])]
    reward_at = episode.labels.reward
    for k in range(5):
        _, rewards, _, _ = env.step(np.array([0]))
        assert rewards[0] == pytest.approx(reward_at[k + 1] - reward_at[k], abs=1e-6)
    _, rewards, dones, _ = env.step(np.array([1]))
    assert dones[0] and rewards[0] == pytest.approx(0.0, abs=1e-6)


def test_the_privileged_columns_are_the_recorded_ground_truth_and_the_observation_is_unchanged(dataset):
    from train.replay_vec_env import ReplaySB3VecEnv

    env = ReplaySB3VecEnv(dataset, 3, seed=4, privileged=True)
    plain = ReplaySB3VecEnv(dataset, 3, seed=4)
    observations, plain_observations = env.reset(), plain.reset()
    seen_carry = False
    for _ in range(300):
        for i in range(3):
            episode, k = dataset.episodes[int(env.replay.episode[i])], int(env.replay.k[i])
            assert np.array_equal(observations[i, :-2], plain_observations[i])
            assert list(observations[i, -2:]) == [episode.receiver_can_carry[k], episode.pull_in_progress[k]]
            seen_carry |= bool(episode.receiver_can_carry[k])
        actions = np.array([0, 0, 0])
        observations, _, _, infos = env.step(actions)
        plain_observations, *_ = plain.step(actions)
    assert seen_carry and env.observation_space.shape == (33,)


@pytest.mark.parametrize("name", ["ppo", "dqn", "recurrent-ppo"])
def test_scores_in_one_batch_equal_the_policys_one_observation_at_a_time(dataset, name):
    """``score_traces`` (frame stacks built for every step at once; the LSTM stepped over all
    episodes in lockstep) against ``AgentPolicy.release_score``, the shipped agents, bit for bit
    (``train.batch_invariant``: a row's bits do not depend on the others, RecurrentPPO's LSTM too)."""
    from train.agent_policy import make_agent
    from train.replay_selection import score_traces

    policy = make_agent(name)
    seen = (policy.observation_kwargs["observation"], policy.observation_kwargs["window"])  # as it was trained
    batched = score_traces(policy.model, name, dataset.episodes, *seen)
    for episode, trace in zip(dataset.episodes, batched):
        policy.reset()
        one_by_one = np.array([policy.release_score(o) for o in episode.observations(*seen)[:episode.steps]])
        assert np.array_equal(trace, one_by_one)


def test_the_decided_score_from_labels_equals_the_one_from_played_branches(dataset):
    """``decided_scores`` reads each release's status from the labels; ``replay_rules`` plays
    it as a branch: the same statuses, threshold by threshold."""
    from train.agent_policy import load_model, shipped_path
    from train.classifier import first_release, replay_rules
    from train.decision import candidates
    from train.replay_selection import decided_scores, score_traces

    model = load_model("dqn", shipped_path("dqn"))
    traces = score_traces(model, "dqn", dataset.episodes)
    thresholds = candidates("dqn", traces)
    env = replay.recording_env()
    by_branches = replay_rules(env, dataset.episodes, traces, thresholds, lambda trace, t: first_release(trace, t, 1))
    by_labels = decided_scores(dataset.episodes, traces, thresholds)
    assert by_labels == by_branches
    assert len({json.dumps(s["statuses"], sort_keys=True) for s in by_labels.values()}) >= 2


def test_selection_reads_only_a_recording_of_the_validation_suite(dataset, validation, tmp_path):
    from train.episodes import load_validation

    assert [e.seed for e in load_validation(validation, 2)] == [0, 1]
    recording_file.save(dataset, tmp_path / "other.h5")
    with pytest.raises(ValueError, match="selection may read only the suites"):
        load_validation(tmp_path / "other.h5", 2)
    with pytest.raises(ValueError, match="selection needs the first 3"):
        load_validation(validation, 3)
    with pytest.raises(ValueError, match="recorded with .* the config's physics are .*patience_s"):
        load_validation(validation, 2, {"observation": "features", "patience_s": 0.8})


def _replay_config(algo: str, tmp_path, training: str, validation_file, **settings):
    from train.config import CONFIG_DIR

    name = {"ppo": "ppo.yml", "qr-dqn": "qrdqn.yml"}[algo]
    data = yaml.safe_load((CONFIG_DIR / "replay" / name).read_text())
    small = {"ppo": {"n_envs": 4, "n_steps": 64, "batch_size": 64, "n_epochs": 1},
             "qr-dqn": {"learning_starts": 100, "buffer_size": 2000}}[algo]
    data[ENV_ID].update(small)
    data["handover_train"].update({"replay_dataset": training, "validation_dataset": str(validation_file),
                                   "eval_freq": 400, "eval_episodes": 2, "checkpoint_freq": 400,
                                   "normalize_episodes": 2, **settings})
    path = tmp_path / f"{algo}.yml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("algo", ["ppo", "qr-dqn"])
def test_a_run_on_recordings_keeps_the_checkpoint_of_best_decided_score_with_its_decision(
        dataset, validation, tmp_path, algo):
    """PPO with the asymmetric critic's recorded columns, QR-DQN with release-time exploration:
    each evaluation is the decided score; ``best.zip`` is the best one's, its decision file
    holds that evaluation's threshold and the zip's hash, and the harness's loader plays it."""
    from train.agent_policy import make_agent, read_decision
    from train.training_run import train_one_run

    recording_file.save(dataset, tmp_path / "train.h5")
    config = _replay_config(algo, tmp_path, str(tmp_path / "train.h5"), validation)
    info = train_one_run(algo, 0, 1200, tmp_path / "run", config)
    log = [json.loads(line) for line in (tmp_path / "run" / "evaluations.jsonl").read_text().splitlines()]
    assert len(log) >= 3 and all("argmax_success_rate" in e and "threshold" in e for e in log)
    best = max(log, key=lambda e: e["objective"])  # the first of the best (a later tie does not replace it)
    decision = read_decision(tmp_path / "run" / "best.zip", algo)
    assert decision["selection"] == "labels" and decision["threshold"] == best["threshold"]
    assert decision["validation"]["objective"] == best["objective"] == info["best_objective"]
    assert info["training_set"]["episodes"] == 5
    agent = make_agent(f"{algo}:{tmp_path / 'run' / 'best.zip'}")
    assert agent.threshold == best["threshold"]


def test_a_resume_on_other_recordings_is_refused(dataset, validation, tmp_path):
    """The run's first session records the sha256 of its recordings (``datasets.json``, and
    ``train.json``); a resume after the training file was replaced is refused, one that reads the
    same bytes goes on."""
    from train.training_run import DATASETS_FILE, train_one_run

    recording_file.save(dataset, tmp_path / "train.h5")
    config = _replay_config("ppo", tmp_path, str(tmp_path / "train.h5"), validation)
    info = train_one_run("ppo", 0, 400, tmp_path / "run", config)
    stored = json.loads((tmp_path / "run" / DATASETS_FILE).read_text())
    assert info["training_set"]["sha256"] == stored and set(stored) == {"training[0]", "validation"}
    assert train_one_run("ppo", 0, 500, tmp_path / "run", config)["steps"] >= 500  # the same recordings: resumed
    recording_file.save(replay.Dataset(dataset.env_kwargs, dataset.stride, dataset.episodes[:4]), tmp_path / "train.h5")
    with pytest.raises(ValueError, match=r"resumed on other recordings than it was trained on \(training\[0\]"):
        train_one_run("ppo", 0, 900, tmp_path / "run", config)


@pytest.mark.parametrize("normalize", [True, False])
def test_the_asymmetric_critic_standardises_only_when_normalize_is_on(dataset, validation, tmp_path, normalize):
    """The asymmetric critic's extractor also standardises the actor's columns; with ``normalize``
    off it passes them as they are (else the no-normalisation ablation changes nothing)."""
    from train.config import load_config
    from train.training_run import build_model, make_replay_vec_env, replay_training_set

    recording_file.save(dataset, tmp_path / "train.h5")
    hyperparams, settings = load_config("ppo", _replay_config("ppo", tmp_path, str(tmp_path / "train.h5"), validation,
                                                              normalize=normalize))
    training_set = replay_training_set(settings, hyperparams.get("env_kwargs") or {})
    env = make_replay_vec_env(hyperparams, settings, 0, training_set)
    standardize = build_model("ppo", hyperparams, settings, env, 0, training_set).policy.features_extractor.standardize
    identity = bool(torch.all(standardize.mean == 0) and torch.all(standardize.std == 1))
    assert identity is not normalize


def test_replay_settings_are_checked_before_anything_runs(tmp_path, validation):
    from train.config import load_config
    from train.training_run import replay_training_set

    bad = [({"validation_dataset": None}, "validation_dataset must be a recording of the validation suite"),
           ({"replay_shaping": "label"}, "replay_shaping must be one of"),
           ({"replay_episodes": 0}, "replay_episodes must be an integer >= 1"),
           ({"replay_dataset": []}, "replay_dataset must be null, a recording's path or a non-empty list")]
    for settings, message in bad:
        with pytest.raises(ValueError, match=message):
            load_config("ppo", _replay_config("ppo", tmp_path, "t.h5", validation, **settings))
    data = yaml.safe_load(_replay_config("ppo", tmp_path, "t.h5", validation).read_text())
    data[ENV_ID]["env_wrapper"] = "train.wrappers.CollapseAfterRelease"
    (tmp_path / "wrapped.yml").write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError, match="env_wrapper must be absent"):
        load_config("ppo", tmp_path / "wrapped.yml")
    _, settings = load_config("ppo", _replay_config("ppo", tmp_path, str(tmp_path / "none.h5"), validation))
    with pytest.raises(ValueError, match="no recording at .*none.h5"):
        replay_training_set(settings, {"observation": "features"})


def test_the_classifier_learns_from_the_same_recordings_with_the_exact_labels(dataset, validation, tmp_path):
    """Its inputs are ``FrameStack``'s, row by row; its labels the exact ones; the rule it
    chooses from the validation recording's labels is what the loaded policy plays."""
    from train.classifier import FRAMES, ClassifierPolicy, FrameStack, recorded_data, train_classifier

    inputs, labels = recorded_data(dataset.episodes)
    first = dataset.episodes[0]
    stack = FrameStack(FRAMES, first.observations().shape[1])
    for k in range(first.steps):
        assert np.array_equal(inputs[k], stack.push(first.observations()[k]))
    assert np.array_equal(labels, np.concatenate([e.labels.handover for e in dataset.episodes]))
    assert 0 < labels.mean() < 1
    recording_file.save(dataset, tmp_path / "train.h5")
    result = train_classifier(tmp_path / "clf", episodes=5, validation_episodes=2, dataset=[tmp_path / "train.h5"],
                              validation_dataset=validation)
    assert result["selection"] == "labels" and result["samples"] == len(labels)
    loaded = ClassifierPolicy.load(tmp_path / "clf" / "classifier.pt")
    assert (loaded.threshold, loaded.confirm) == (result["threshold"], result["confirm"])


def test_a_classifier_of_raw_changes_reads_that_observation_in_the_env_and_in_the_recording(dataset, validation, tmp_path):
    """Trained on ``raw_changes`` (window 17) of the recordings, its file names the observation;
    loaded, the harness gives it that observation (``observation_kwargs``), and its one-at-a-time
    probabilities on the env's observations are its batched ones on the recording's; a file whose
    inputs do not fit its observation is refused naming ``inputs``."""
    import json

    from eval.harness import observation_kwargs
    from handover_gym.env import ShadowHandoverEnv
    from train.classifier import ClassifierPolicy, train_classifier

    seen = {"observation": "raw_changes", "window": 17}
    recording_file.save(dataset, tmp_path / "train.h5")
    result = train_classifier(tmp_path / "clf", episodes=5, validation_episodes=2, dataset=[tmp_path / "train.h5"],
                              validation_dataset=validation,
                              observation=seen, hidden=16, epochs=2, batch_size=256)
    assert result["samples"] == sum(e.steps for e in dataset.episodes)
    loaded = ClassifierPolicy.load(tmp_path / "clf" / "classifier.pt")
    assert observation_kwargs(loaded, {}) == seen and loaded.mean.shape == (6 * 3 * 20,)
    episode = dataset.episodes[0]
    env = ShadowHandoverEnv(**dataset.env_kwargs, **seen)
    observation, _ = env.reset(seed=episode.seed, options={"scenario": episode.scenario})
    loaded.reset()
    one_at_a_time = []
    for _ in range(episode.steps):
        one_at_a_time.append(loaded.probability(observation))
        observation = env.step(0)[0]
    assert np.array_equal(one_at_a_time, loaded.probabilities(episode.observations("raw_changes", 17)[:episode.steps]))
    meta_path = tmp_path / "clf" / "classifier.json"
    meta = json.loads(meta_path.read_text())
    meta_path.write_text(json.dumps({**meta, "observation": {"observation": "raw", "window": 17}}))
    with pytest.raises(ValueError, match="inputs"):
        ClassifierPolicy.load(tmp_path / "clf" / "classifier.pt")


def test_scoring_on_labels_gives_the_harness_records_by_replay(validation, tmp_path):
    """``eval.labelled``'s status and latency per (policy, episode) are those of the harness,
    which plays each release from the recording's snapshots."""
    from eval.harness import evaluate
    from eval.labelled import evaluate_labelled
    from train.episodes import validation_scenarios

    names = ["gmm-bayes", "never", "oracle", "clock@1.5"]
    labelled = evaluate_labelled(validation, names, tmp_path / "labelled")["records"]
    evaluate(validation_scenarios(episodes=2), names, tmp_path / "harness", workers=1, progress=False, play="replay")
    played = [json.loads(line) for line in (tmp_path / "harness" / "episodes.jsonl").read_text().splitlines()]
    key = lambda r: (r["policy"], r["index"])  # noqa: E731
    assert sorted((key(r), r["status"], r["latency_s"]) for r in labelled) == \
        sorted((key(r), r["status"], r["latency_s"]) for r in played)
    assert len({r["status"] for r in labelled}) >= 2


def test_a_training_set_may_not_use_the_seeds_that_draw_a_suites_scenario():
    """v2's env seed 1001 draws validation's first scenario and 2002 test's (v3's the same up to its
    gentle coin at the pull); ``handover record --episodes`` refuses a seed range holding them."""
    from eval.recording import record_command
    from handover_gym.env import ShadowHandoverEnv
    from handover_gym.suites import SAMPLER_SUITES, SUITES, load_suite

    env = ShadowHandoverEnv(version=2)
    for name in SAMPLER_SUITES:
        _, info = env.reset(seed=SUITES[name][0])
        assert info["scenario"] == load_suite(name)[0].to_dict()
    for seed, episodes in ((0, 2000), (2002, 1), (1000, 2)):
        with pytest.raises(ValueError, match="first scenarios of the suites"):
            record_command("x.h5", episodes=episodes, seed=seed)


def test_the_driver_trains_the_replay_configs_and_ablates_their_items(tmp_path):
    """``--configs replay``: the four algorithms' files of train/configs/replay/; QR-DQN has no
    real-env config; each ablation variant changes its one setting of the full config."""
    from train.config import load_config
    from train.driver import REPLAY_ABLATIONS, _algos, _variants, ablation_configs

    assert _algos("ppo,dqn,qr-dqn,recurrent-ppo", "replay") == ["ppo", "dqn", "qr-dqn", "recurrent-ppo"]
    with pytest.raises(ValueError, match="qr-dqn"):
        _algos("qr-dqn", "real")
    configs = ablation_configs("ppo", tmp_path / "ppo", "replay")
    _, full = load_config("ppo", configs["full"])
    assert full["replay_dataset"] and full["replay_shaping"] == "none" and full["asymmetric_critic"]
    full_hyperparams = load_config("ppo", configs["full"])[0]

    def changes(path):
        hyperparams, settings = load_config("ppo", path)
        return ({k: v for k, v in hyperparams.items() if v != full_hyperparams.get(k)},
                {k: v for k, v in settings.items() if v != full[k]})

    changed = {variant: changes(path) for variant, path in configs.items() if variant != "full"}
    env_kwargs = full_hyperparams["env_kwargs"]
    assert changed == {"exact-shaping": ({}, {"replay_shaping": "exact"}),
                       "receiver-can-carry-label": ({}, {"replay_shaping": "receiver-can-carry"}),
                       "no-asymmetric-critic": ({}, {"asymmetric_critic": False}),
                       "no-normalisation": ({}, {"normalize": False}),
                       "500-episodes": ({}, {"replay_episodes": 500}),
                       "window-10": ({"env_kwargs": {**env_kwargs, "window": 10}}, {}),
                       "window-25": ({"env_kwargs": {**env_kwargs, "window": 25}}, {}),
                       "frame-stack-16": ({"frame_stack": 16}, {}),
                       "forces-history-25": ({"env_kwargs": {**env_kwargs, "observation": "forces", "window": 25},
                                              "frame_stack": 1}, {"asymmetric_critic": False}),
                       "raw-electrodes-5": ({"env_kwargs": {**env_kwargs, "observation": "raw", "window": 5},
                                              "frame_stack": 1}, {"asymmetric_critic": False}),
                       "small-batches": ({"batch_size": 512, "n_epochs": 10}, {})}  # no-shaping: PPO's full config
    configs = ablation_configs("dqn", tmp_path / "dqn", "replay")
    assert set(configs) == set(REPLAY_ABLATIONS) - {"exact-shaping", "no-asymmetric-critic"}  # DQN: exact, no critic
    with pytest.raises(ValueError, match="variants must be comma-separated names of .*window-10"):
        _variants("window-10,windw-25", "replay")
    assert _variants("window-10", "replay") == ["window-10"] and _variants(None, "replay") is None


def test_selection_reads_validation_and_validation_gentle_together(validation, tmp_path):
    """A list of selection recordings: each file's suite found from its episodes, their episodes
    scored together; a file of another suite in the list is still refused."""
    from eval.recording import record_command
    from handover_gym.suites import load_suite
    from train.episodes import load_validation

    gentle = tmp_path / "validation-gentle.h5"
    record_command(gentle, suite="validation-gentle", first=1)
    episodes = load_validation([validation, gentle], 1)
    assert [e.scenario for e in episodes] == [load_suite("validation")[0].to_dict(),
                                             load_suite("validation-gentle")[0].to_dict()]
    record_command(tmp_path / "gentle-pulls.h5", suite="gentle-pulls", first=1)
    with pytest.raises(ValueError, match="selection may read only the suites"):
        load_validation([validation, tmp_path / "gentle-pulls.h5"], 1)
