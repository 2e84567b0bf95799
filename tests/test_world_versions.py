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
