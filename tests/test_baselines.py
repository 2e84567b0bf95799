"""The GMM–Bayes rule (Algorithm 1) and the rule baselines."""

import timeit

import numpy as np
import pytest

from baselines import BASELINES, make_baseline
from baselines.gmm_bayes import GmmBayesPolicy, Mixture, load_model, pull_features
from handover_gym.observations import DEVIATION_E, FEATURES_DIM, FORCE_SCALE_N, LOAD, LOAD_CHANGE


def test_mixture_from_parameters_equals_scikit_learn_to_1e_9():
    from sklearn.mixture import GaussianMixture

    rng = np.random.default_rng(0)
    x = np.concatenate([rng.normal(0, 1, (300, 6)), rng.normal(2, 0.5, (300, 6))])
    gm = GaussianMixture(n_components=4, covariance_type="full", random_state=0).fit(x)
    mixture = Mixture(gm.weights_, gm.means_, gm.precisions_cholesky_)
    probe = rng.normal(1, 2, (50, 6))
    ours = np.array([mixture.log_likelihood(p) for p in probe])
    np.testing.assert_allclose(ours, gm.score_samples(probe), rtol=0, atol=1e-9)


def test_shipped_model_decides_fast():
    model = load_model()
    theta = pull_features(np.random.default_rng(1).normal(size=9))
    seconds = min(timeit.repeat(lambda: (model.pull.log_likelihood(theta), model.other.log_likelihood(theta)),
                                number=2000, repeat=3)) / 2000
    assert seconds < 1e-3  # the benchmark's figure is ~tens of µs; this only guards against a 10x regression


def test_features_use_atan2_over_the_full_circle():
    deviation = np.array([-1.0, -1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, -2.0])
    theta = pull_features(deviation)
    assert theta[0] == pytest.approx(-3 * np.pi / 4)  # arctan(y/x) would give +pi/4
    assert theta[3] == pytest.approx(np.pi / 4)  # elevation of (1, 0, 1)
    assert theta[5] == pytest.approx(-np.pi / 2)


def _event_observation(deviation, load_change_N=1.0):
    obs = np.zeros(FEATURES_DIM, dtype=np.float32)
    obs[LOAD_CHANGE] = load_change_N / FORCE_SCALE_N
    obs[DEVIATION_E] = np.asarray(deviation) / FORCE_SCALE_N
    return obs


def test_recursive_posterior_accumulates_and_never_locks():
    model = load_model()
    policy = GmmBayesPolicy(model.with_thresholds(posterior=0.99))
    policy.reset()
    assert policy.act(np.zeros(FEATURES_DIM, dtype=np.float32)) == 0 and policy.p_pull == 0.5  # no event: unchanged
    pull_like = model.pull.means[np.argmax(model.pull.weights)]
    other_like = model.other.means[np.argmax(model.other.weights)]
    # a direction that ϑ maps back to the mixture means is hard to build; drive the posterior with
    # the likelihoods directly through observations whose ϑ is the component mean's
    deviation_pull = _deviation_for(pull_like)
    deviation_other = _deviation_for(other_like)
    for _ in range(50):
        policy.act(_event_observation(deviation_other))
    assert policy.p_pull == pytest.approx(1e-3)  # floored, not 0
    decisions = [policy.act(_event_observation(deviation_pull)) for _ in range(50)]
    assert decisions[-1] == 1  # evidence can still lift it
    policy.reset()
    assert policy.p_pull == 0.5


def _deviation_for(theta):
    """A Δᴱf (9,) whose (θ, φ) per finger are ``theta`` (6,)."""
    t, p = theta[0::2], theta[1::2]
    return np.stack([np.cos(p) * np.cos(t), np.cos(p) * np.sin(t), np.sin(p)], axis=1).ravel()


def test_rules():
    threshold = make_baseline("threshold@0.5")
    assert threshold.act(_event_observation(np.zeros(9), load_change_N=0.4)) == 0
    assert threshold.act(_event_observation(np.zeros(9), load_change_N=0.6)) == 1
    share = make_baseline("load-share@0.5")
    share.reset()
    settled = np.zeros(FEATURES_DIM, dtype=np.float32)
    settled[LOAD] = (0.0, 0.0, 0.16)  # the weight, carried by the hand
    lifted = settled.copy()
    lifted[LOAD] = (0.0, 0.0, 0.04)  # the receiver carries three quarters of it
    assert share.act(settled) == 0
    assert [share.act(lifted) for _ in range(3)] == [0, 0, 1]
    assert make_baseline("never").act(lifted) == 0


@pytest.mark.parametrize("name", ["nope", "never@1", "gmm-bayes@high"])
def test_unknown_policy_is_rejected(name):
    with pytest.raises(ValueError, match="policy"):
        make_baseline(name)


@pytest.mark.parametrize("name", ["gmm-bayes@", "gmm-bayes@nan", "gmm-bayes@1e400", "gmm-bayes@2", "gmm-bayes@-1",
                                  "gmm-ml@1", "threshold@inf", "threshold@-5", "threshold@1_0", "threshold@0_5", "threshold@ 1",
                                  "load-share@1e9", "load-share@0"])
def test_parameter_outside_its_range_is_rejected_naming_the_range(name):
    with pytest.raises(ValueError, match=r"must be .*a number in \(") as err:
        make_baseline(name)
    assert repr(name) in str(err.value)


@pytest.mark.parametrize("name, attribute, value", [("threshold@9.5", "threshold", 9.5 / FORCE_SCALE_N),
                                                    ("load-share@0.01", "fraction", 0.01)])
def test_parameter_inside_its_range_is_used(name, attribute, value):
    assert getattr(make_baseline(name), attribute) == pytest.approx(value)


def test_every_listed_policy_builds():
    assert [make_baseline(n).name for n in BASELINES] == list(BASELINES)


def test_compiled_features_equal_the_numpy_definition():
    from baselines.gmm_bayes import _pull_features_kernel

    rng = np.random.default_rng(4)
    for _ in range(20):
        deviation = rng.normal(size=9)
        out = np.empty(6)
        _pull_features_kernel(deviation, out)
        np.testing.assert_allclose(out, pull_features(deviation), rtol=0, atol=1e-12)
