"""Data and fitting for the GMM–Bayes rule, as the paper builds them (Sec. II-C).

``collect``: rollouts of the training distribution (``scenarios.sample``) with the effort controller
running and a never-release policy; every sample's event statistic Δᴮf_L (N), its pull features ϑ
and its label from the ground truth — 1 while a pull is in progress, 0 while another event is (an
unintended grasp is "other": it does not end in a handover), 2 in quiet time.  ``fit``: Δf_th from the quiet samples ("chosen experimentally from data collected
while perturbing the object with the effort controller running", Sec. II-C-1: here the 99.5th
percentile of Δᴮf_L in quiet time, so that sensor noise alone triggers one sample in 200), then
one Gaussian mixture per class on the samples above it, the number of components chosen by BIC
over K = 1..8 (the paper chose by the likelihood's increase and found 4 for pull, 5 for other).
Beside it ``fit`` writes the paper's K = 4 / 5 model (``<out stem>_k4.npz``: shipped as
``gmm_bayes.PAPER_K_MODEL_FILE``, the ``gmm-bayes-k4`` policy) from the same samples and threshold.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from baselines.gmm_bayes import GmmBayesModel, Mixture, pull_features
from handover_gym.observations import DEVIATION_E, FORCE_SCALE_N, LOAD_CHANGE

QUIET_PERCENTILE = 99.5
MAX_COMPONENTS = 8
PAPER_K_PULL, PAPER_K_OTHER = 4, 5  # paper Sec. II-C-2
# The paper-K variant is not tuned (tuning looks at ``gmm-bayes``): it keeps th = 0.995, the
# posterior threshold the fit used before v1's tuning, with which it was measured.
PAPER_K_POSTERIOR_THRESHOLD = 0.995
LABEL_OTHER, LABEL_PULL, LABEL_QUIET = 0, 1, 2


def collect(episodes: int, out_path: Path, seed: int = 0) -> dict:
    from handover_gym.env import ShadowHandoverEnv

    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be an integer >= 1, got {episodes!r}")
    env = ShadowHandoverEnv()
    load_change, theta, label = [], [], []
    for i in range(episodes):
        obs, info = env.reset(seed=seed + i)
        while True:
            obs, _, terminated, truncated, info = env.step(0)
            if terminated or truncated:
                break
            load_change.append(float(obs[LOAD_CHANGE]) * FORCE_SCALE_N)
            theta.append(pull_features(obs[DEVIATION_E].astype(float)))
            label.append(LABEL_PULL if info["pull_in_progress"] else
                         LABEL_OTHER if info["active_events"] else LABEL_QUIET)
    np.savez(out_path, load_change_N=np.array(load_change), theta=np.array(theta), label=np.array(label),
             episodes=episodes, seed=seed)
    counts = np.bincount(label, minlength=3)
    return {"samples": len(label), "other": int(counts[0]), "pull": int(counts[1]), "quiet": int(counts[2])}


def _fit_mixture(x: np.ndarray, seed: int) -> tuple[Mixture, int, list[float], dict[int, Mixture]]:
    """The BIC's choice over K = 1..MAX_COMPONENTS, its K, the BICs, and every K's mixture."""
    from sklearn.mixture import GaussianMixture

    fits, bics = [], []
    for k in range(1, MAX_COMPONENTS + 1):
        gm = GaussianMixture(n_components=k, covariance_type="full", n_init=2, random_state=seed).fit(x)
        fits.append(gm)
        bics.append(float(gm.bic(x)))
    mixtures = {gm.n_components: Mixture(gm.weights_, gm.means_, gm.precisions_cholesky_) for gm in fits}
    best = fits[int(np.argmin(bics))]
    return mixtures[best.n_components], best.n_components, bics, mixtures


def fit(data_path: Path, out_path: Path, seed: int = 0, posterior_threshold: float = 0.99,
        ml_threshold: float = 0.97) -> dict:
    """Fit the model.  The thresholds th default to the values ``handover tune`` chose on the v1
    validation suite for the shipped model (0.99 recursive: success 45.0 % against 44.0 % at
    0.995 and 42.5 % at 0.9; 0.97 maximum likelihood: 45.0 % against 43.5 % at 0.9); a refitted
    model should be tuned again."""
    with np.load(data_path) as data:
        missing = sorted({"load_change_N", "theta", "label"} - set(data.files))
        if missing:
            raise ValueError(f"{data_path}: not a dataset of 'handover collect' (no {missing})")
        load_change, theta, label = data["load_change_N"], data["theta"], data["label"]
    if not np.any(label == LABEL_QUIET):
        raise ValueError(f"{data_path}: no quiet-time sample to set Δf_th from; collect more episodes")
    threshold_N = float(np.percentile(load_change[label == LABEL_QUIET], QUIET_PERCENTILE))
    detected = load_change > threshold_N
    pull_x, other_x = theta[detected & (label == LABEL_PULL)], theta[detected & (label != LABEL_PULL)]
    for name, x in (("pull", pull_x), ("other", other_x)):
        if len(x) < MAX_COMPONENTS:  # a mixture of K components needs at least K samples
            raise ValueError(f"{data_path}: {len(x)} {name} samples above Δf_th = {threshold_N:.3f} N, fewer than "
                             f"the {MAX_COMPONENTS} the largest mixture needs; collect more episodes")
    pull, k_pull, bic_pull, pulls = _fit_mixture(pull_x, seed)
    other, k_other, bic_other, others = _fit_mixture(other_x, seed)
    GmmBayesModel(pull, other, threshold_N, posterior_threshold, ml_threshold).save(out_path)
    GmmBayesModel(pulls[PAPER_K_PULL], others[PAPER_K_OTHER], threshold_N, PAPER_K_POSTERIOR_THRESHOLD,
                  ml_threshold).save(Path(out_path).with_name(Path(out_path).stem + "_k4.npz"))
    return {"load_change_threshold_N": threshold_N, "pull_samples": int(len(pull_x)),
            "other_samples": int(len(other_x)), "k_pull": k_pull, "k_other": k_other,
            "bic_pull": bic_pull, "bic_other": bic_other}
