"""The observation builder: the paper's features computed as the paper defines them."""

import numpy as np
import pytest

from handover_gym.observations import (DEFAULT_WINDOW, DEVIATION_E, F_B, F_E, FEATURES_DIM, FORCE_SCALE_N, LOAD, LOAD_CHANGE,
                                       MAX_WINDOW, ObservationBuilder)


@pytest.mark.parametrize("window", [DEFAULT_WINDOW, 6])
def test_features_are_the_papers_signals(window):
    rng = np.random.default_rng(0)
    builder = ObservationBuilder("features", window=window)
    f_B, f_E = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
    builder.reset(f_B, f_E, None)
    history_B, history_E = [f_B] * window, [f_E] * window
    for _ in range(9):
        f_B, f_E = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
        builder.push(f_B, f_E, None)
        history_B, history_E = history_B[1:] + [f_B], history_E[1:] + [f_E]
    obs = builder.observation()
    load = np.array([b.sum(axis=0) for b in history_B])  # ᴮf_L = Σ_j ᴮf_j per sample
    half = window // 2  # W¹ the oldest, W² the newest half; for 5 the middle sample is in neither
    expected = [
        (F_E, history_E[-1].ravel()), (F_B, history_B[-1].ravel()), (LOAD, load[-1]),
        (LOAD_CHANGE, np.linalg.norm(load[-half:].mean(axis=0) - load[:half].mean(axis=0))),  # |E[W²] - E[W¹]|
        (DEVIATION_E, (builder.reference_E - np.mean(history_E, axis=0)).ravel()),  # ᴱf̄ - E[ᴱW]
    ]
    covered = np.concatenate([np.arange(FEATURES_DIM)[field].ravel() for field, _ in expected])
    np.testing.assert_array_equal(np.sort(covered), np.arange(FEATURES_DIM))  # the fields tile the vector
    for field, value in expected:
        np.testing.assert_allclose(obs[field], (np.asarray(value) / FORCE_SCALE_N).astype(np.float32),
                                   rtol=1e-6, atol=1e-7, err_msg=str(field))


def test_the_middle_sample_of_the_default_window_is_in_neither_half():
    """Window 5: a load step in the middle sample alone leaves Δᴮf_L at 0 (W¹ = samples 1-2,
    W² = samples 4-5); the same step in the newest sample shows as the step over FORCE_SCALE_N."""
    zero, step = np.zeros((3, 3)), np.zeros((3, 3))
    step[0, 2] = 1.0  # 1 N along z on the thumb
    builder = ObservationBuilder("features", window=DEFAULT_WINDOW)
    builder.reset(zero, zero, None)
    for f_B in (step, zero, zero):  # the step is now the middle (third) sample of five
        builder.push(f_B, zero, None)
    assert builder.observation()[LOAD_CHANGE] == 0.0
    builder.reset(zero, zero, None)
    for f_B in (zero, zero, zero, step, step):  # W¹ = (zero, zero), the middle zero, W² = (step, step)
        builder.push(f_B, zero, None)
    assert builder.observation()[LOAD_CHANGE] == pytest.approx(1.0 / FORCE_SCALE_N)


def test_forces_window_is_oldest_first():
    builder = ObservationBuilder("forces", window=3)
    builder.reset(np.zeros((3, 3)), np.zeros((3, 3)), None)
    builder.push(np.ones((3, 3)), 2 * np.ones((3, 3)), None)
    obs = builder.observation()
    assert obs.shape == (3, 18)
    np.testing.assert_array_equal(obs[:2], 0.0)
    np.testing.assert_allclose(obs[2], np.r_[np.ones(9), 2 * np.ones(9)] / FORCE_SCALE_N)


@pytest.mark.parametrize("mode, window", [("pixels", 5), ("features", 1), ("forces", 2.5)])
def test_bad_mode_or_window_is_rejected(mode, window):
    with pytest.raises(ValueError, match="observation|window"):
        ObservationBuilder(mode, window)


@pytest.mark.parametrize("window", [MAX_WINDOW + 1, 10**6])
def test_a_window_beyond_the_maximum_is_rejected_by_the_env(window):
    from handover_gym.env import ShadowHandoverEnv

    with pytest.raises(ValueError, match=rf"window must be an integer in \[2, {MAX_WINDOW}\]"):
        ShadowHandoverEnv(observation="forces", window=window)


def test_the_maximum_window_is_the_longest_event_and_is_accepted():
    from handover_gym.scenarios import EVENT_DURATION_RANGE_S
    from handover_gym.session import CONTROL_PERIOD_S

    assert MAX_WINDOW == round(EVENT_DURATION_RANGE_S[1] / CONTROL_PERIOD_S)  # the reason it has (its comment)
    assert ObservationBuilder("forces", MAX_WINDOW).forces_window.shape == (MAX_WINDOW, 18)
