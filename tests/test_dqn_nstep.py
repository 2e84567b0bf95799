"""The shipped DQN's 8-step returns: loading it warns of nothing, and its replay
buffer really sums 8 rewards per sampled transition."""

import warnings

import numpy as np
import pytest

from train.agent_policy import load_model, shipped_path
from train.checkpoints import save_model

N_STEPS = 8  # train/configs/dqn_release_time.yml, the shipped DQN's config


def loaded_quietly(path):
    """The DQN at ``path`` and the warnings its loading raised."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model = load_model("dqn", path)
    return model, [str(w.message) for w in caught]


def sampled_returns(buffer, rewards: np.ndarray) -> np.ndarray:
    """The reward that ``buffer`` gives back for each of the first transitions of an episode with
    ``rewards`` (no episode end among them), sampled by index."""
    n = buffer.n_envs  # every env gets the same episode, so whichever the sample picks gives the same sum
    obs = np.zeros((n, *buffer.obs_shape), dtype=np.float32)
    for r in rewards:
        buffer.add(obs, obs, np.zeros((n, 1)), np.full(n, r), np.zeros(n, dtype=bool), [{}] * n)
    starts = np.arange(len(rewards) - N_STEPS)
    return buffer._get_samples(starts, env=None).rewards.numpy().ravel()


def test_the_shipped_dqn_loads_without_the_false_n_steps_warning_and_sums_8_rewards():
    model, caught = loaded_quietly(shipped_path("dqn"))
    assert not [m for m in caught if "n_steps" in m], caught
    assert model.n_steps == N_STEPS and model.replay_buffer.n_steps == N_STEPS
    rewards = 2.0 ** np.arange(3 * N_STEPS)  # distinct powers of two: every sum names its terms
    assert model.gamma == 1.0  # so an n-step return is the plain sum of n rewards
    expected = [rewards[i:i + N_STEPS].sum() for i in range(2 * N_STEPS)]
    np.testing.assert_array_equal(sampled_returns(model.replay_buffer, rewards), expected)


def test_a_dqn_saved_by_the_project_loads_quietly_with_sb3s_own_load(tmp_path):
    """The project's files leave the buffer class SB3 chose out, so that any loader (rl-zoo3, a
    user's ``DQN.load``) is quiet too, and SB3 chooses the n-step buffer again."""
    from stable_baselines3 import DQN

    model, _ = loaded_quietly(shipped_path("dqn"))
    save_model(model, tmp_path / "again.zip")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        again = DQN.load(tmp_path / "again.zip", device="cpu")
    assert [str(w.message) for w in caught] == [] and again.replay_buffer.n_steps == N_STEPS


def test_the_warning_is_silenced_only_where_it_is_false(tmp_path):
    """A file whose saved buffer kwargs do not set up the model's n_steps keeps SB3's warning."""
    import zipfile

    from stable_baselines3.common.buffers import NStepReplayBuffer
    from stable_baselines3.common.save_util import data_to_json, json_to_data

    path = tmp_path / "one_step_buffer.zip"
    with zipfile.ZipFile(shipped_path("dqn")) as src, zipfile.ZipFile(path, "w") as dst:
        for item in src.infolist():
            payload = src.read(item.filename)
            if item.filename == "data":
                data = json_to_data(payload.decode())
                data["replay_buffer_kwargs"] = {"n_steps": 1, "gamma": 1.0}
                data["replay_buffer_class"] = NStepReplayBuffer  # as files written before save_exclusions hold it
                payload = data_to_json(data).encode()
            dst.writestr(item, payload)
    with pytest.warns(UserWarning, match="is ignored because a custom"):
        load_model("dqn", path)
