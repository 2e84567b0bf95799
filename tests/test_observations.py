"""The observation builder: the paper's features computed as the paper defines them."""

import numpy as np
import pytest

from handover_gym.observations import FORCE_SCALE_N, ObservationBuilder


def test_features_are_the_papers_signals():
    rng = np.random.default_rng(0)
    builder = ObservationBuilder("features", window=6)
    f_B, f_E = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
    builder.reset(f_B, f_E, None)
    history_B, history_E = [f_B] * 6, [f_E] * 6
    for _ in range(9):
        f_B, f_E = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
        builder.push(f_B, f_E, None)
        history_B, history_E = history_B[1:] + [f_B], history_E[1:] + [f_E]
    obs = builder.observation()
    load = np.array([b.sum(axis=0) for b in history_B])  # ᴮf_L = Σ_j ᴮf_j per sample
    expected = np.concatenate([
        history_E[-1].ravel(), history_B[-1].ravel(), load[-1],
        [np.linalg.norm(load[3:].mean(axis=0) - load[:3].mean(axis=0))],  # |E[W²] - E[W¹]|
        (builder.reference_E - np.mean(history_E, axis=0)).ravel(),  # ᴱf̄ - E[ᴱW]
    ]) / FORCE_SCALE_N
    np.testing.assert_allclose(obs, expected.astype(np.float32), rtol=1e-6, atol=1e-7)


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
