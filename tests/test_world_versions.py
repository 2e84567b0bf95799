"""The env's versions (issue 18 item 4): v2 is registered and the default; v1 stays, unchanged."""

import hashlib
import json

import gymnasium as gym
import numpy as np
import pytest

import handover_gym  # noqa: F401  (registers the environments)
import train
from handover_gym.env import LATEST_VERSION, ShadowHandoverEnv
from handover_gym.person import Person, PersonV2
from handover_gym.scenarios import SAMPLER_V2, SamplerRanges

# A paper-protocol scenario of v1's suite (paper.json before issue 18), as v1 played it.
V1_PAPER_SCENARIO = {
    "object": {"shape": "cube", "size": 0.05, "mass": 0.08, "friction": 1.0},
    "events": [{"type": "rotate_cw", "start": 0.59, "duration": 0.769, "magnitude": 0.0406, "direction": None},
               {"type": "pull", "start": 2.367, "duration": 0.635, "magnitude": 4.942, "direction": None,
                "grip_time": 0.3, "grip_capacity": 10.0, "lead": 0.1}],
    "sensor": {"noise_scale": 1.0, "drift_scale": 1.0}, "duration": 4.867}


def episode_digest(env, seed, scenario=None, release_at_s=None):
    """(sha256 prefix of every observation, reward and the outcome, the status) of one episode."""
    digest = hashlib.sha256()
    obs, info = env.reset(seed=seed, options=None if scenario is None else {"scenario": scenario})
    digest.update(obs.tobytes())
    while True:
        action = int(release_at_s is not None and info["time_s"] >= release_at_s - 1e-9)
        obs, reward, terminated, truncated, info = env.step(action)
        digest.update(obs.tobytes())
        digest.update(np.float64(reward).tobytes())
        if terminated or truncated:
            digest.update(json.dumps(info.get("outcome"), sort_keys=True).encode())
            return digest.hexdigest()[:16], info.get("outcome", {}).get("status")


# Measured on v1 before issue 18's change (commit f2c8bfc), with /tmp's pin script; the same digests
# after it: v1 plays bit for bit as it did.
@pytest.mark.parametrize("seed, scenario, release_at_s, expected", [
    (3, V1_PAPER_SCENARIO, None, ("6304c9e9a1bc15ad", "missed_handover")),
    (7, None, None, ("25abad1e527f73c8", "held")),  # a scenario drawn by v1's sampler
    (11, V1_PAPER_SCENARIO, 2.367 + 0.3, ("2df6e4c25ce43e1b", "handover")),
])
def test_v1_plays_as_it_did_before_v2_bit_for_bit(seed, scenario, release_at_s, expected):
    env = gym.make("handover_gym/ShadowHandover-v1").unwrapped
    assert episode_digest(env, seed, scenario, release_at_s) == expected


def test_v2_is_registered_and_the_default_and_v1_keeps_its_receiver_and_sampler():
    assert train.ENV_ID == "handover_gym/ShadowHandover-v2"
    v1 = gym.make("handover_gym/ShadowHandover-v1").unwrapped
    v2 = gym.make("handover_gym/ShadowHandover-v2").unwrapped
    assert (v1.version, v2.version, ShadowHandoverEnv().version) == (1, 2, LATEST_VERSION) == (1, 2, 2)
    assert v1.sampler == SamplerRanges() and v2.sampler == SAMPLER_V2
    v1.reset(seed=0)
    v2.reset(seed=0)
    assert type(v1._session.person) is Person and type(v2._session.person) is PersonV2
    # v2's BioTac responds to shear as the real one does (issue 18 item 3); v1's as it did
    assert v1._session.force_source.params.shear_model == "patch_shift"
    assert v2._session.force_source.params.shear_model == "skin_stretch"


def test_a_sampler_dict_overrides_the_versions_own_ranges():
    env = ShadowHandoverEnv(sampler={"pull_probability": 1.0})
    assert env.sampler.pull_probability == 1.0 and env.sampler.grip_margin == SAMPLER_V2.grip_margin


@pytest.mark.parametrize("version", [0, 3, "2", True, None])
def test_an_unknown_version_is_refused_naming_the_allowed_ones(version):
    with pytest.raises(ValueError, match=r"version must be one of \[1, 2\]"):
        ShadowHandoverEnv(version=version)


def test_v2_passes_gymnasiums_env_checker():
    from gymnasium.utils.env_checker import check_env

    check_env(gym.make("handover_gym/ShadowHandover-v2").unwrapped, skip_render_check=True)


def test_a_session_built_by_an_experiment_is_the_envs_latest_world_unless_told():
    """``GraspSession``'s default receiver and BioTac are ``VERSIONS[LATEST_VERSION]``'s, as the
    env's (on main: v1's ``Person`` and ``patch_shift``, so the holding table, the sensor report and
    the bench ran on v1); ``version=1`` gives v1's; an unknown version is refused."""
    from handover_gym.objects import ObjectSpec
    from handover_gym.session import GraspSession
    from handover_gym.versions import VERSIONS

    latest = GraspSession(ObjectSpec("cube"))
    assert latest.version == LATEST_VERSION and latest.person_model is VERSIONS[LATEST_VERSION].person_model is PersonV2
    assert latest.force_source.params.shear_model == "skin_stretch"
    v1 = GraspSession(ObjectSpec("cube"), version=1)
    assert v1.person_model is Person and v1.force_source.params.shear_model == "patch_shift"
    with pytest.raises(ValueError, match=r"version must be one of \[1, 2\], got 3"):
        GraspSession(ObjectSpec("cube"), version=3)


@pytest.mark.parametrize("version", [1, 2])
def test_the_holding_table_runs_on_the_version_asked_for_and_says_which(version, monkeypatch):
    import eval.holding

    worlds = []

    def episode(session, event_type, seed):
        worlds.append((session.person_model, session.force_source.params.shear_model))
        return eval.holding.HoldingResult(0.001, 1.0, True)

    monkeypatch.setattr(eval.holding, "run_holding_episode", episode)
    table = eval.holding.holding_table(version=version) if version != 2 else eval.holding.holding_table()
    expected = {1: (Person, "patch_shift"), 2: (PersonV2, "skin_stretch")}[version]
    assert set(worlds) == {expected}
    assert table["version"] == version and table["shear_model"] == expected[1]
    assert table["world"].startswith(f"world v{version} ({expected[0].__name__} receiver")


@pytest.mark.parametrize("command", [["holding"], ["sensor-report"], ["paper"], ["figure", "rotation-forces"],
                                     ["bench"]])
def test_every_experiment_command_refuses_an_unknown_version_in_one_line(command, tmp_path, capsys):
    from eval.cli import main

    assert main([*command, "--out", str(tmp_path / "out"), "--version", "3"]) == 2
    assert capsys.readouterr().err.strip().endswith("version must be one of [1, 2], got 3")
    assert not (tmp_path / "out").exists()
