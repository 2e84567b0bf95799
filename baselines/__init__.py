"""Release policies that are not learned: the paper's GMM–Bayes rule (Algorithm 1) and simple rules.

Each implements ``handover_gym.policy.ReleasePolicy`` on the ``features`` observation (the
paper's signals; see ``handover_gym.observations``).  ``make_baseline`` builds one by name; the
lookup that also knows learned agents is ``eval.policies.make_policy``, above both this folder and
``train/``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from handover_gym.policy import ReleasePolicy

BASELINES = ("never", "threshold", "load-share", "gmm-bayes", "gmm-ml", "gmm-bayes-k4", "clock", "count")


class ParameterRange(NamedTuple):
    """The open interval (lo, hi) a ``NAME@VALUE`` value must lie in, and what the value is."""

    lo: float
    hi: float
    meaning: str


# The tunable parameter of each baseline that has one.  Outside these intervals a rule degenerates
# into another baseline (it releases at the first sample or never), so the value is rejected.
PARAMETER_RANGES = {
    # Δf_th in N: at or below 0 the BioTac noise alone exceeds it at once; 10 N is the default
    # over-force limit (outcome.FORCE_LIMIT_N), past which the episode ends before it can trigger.
    "threshold": ParameterRange(0.0, 10.0, "the load-change threshold Δf in N"),
    # The hand's share of the settled load: a share >= 1 holds from the first sample, <= 0 never.
    "load-share": ParameterRange(0.0, 1.0, "the load fraction below which the hand releases"),
    # th on p(pull | ϑ) (paper Eq. 4-5): >= 1 can never be exceeded (the posterior is floored in
    # (1e-3, 1 - 1e-3)), <= 0 releases at the first event.
    "gmm-bayes": ParameterRange(0.0, 1.0, "the posterior threshold th"),
    "gmm-ml": ParameterRange(0.0, 1.0, "the maximum-likelihood threshold th"),
    "gmm-bayes-k4": ParameterRange(0.0, 1.0, "the posterior threshold th"),
    # The leak detectors: a release time within the spec's longest scenario, a load-change count
    # (an integer, checked by make_baseline) of at most 100 events.
    "clock": ParameterRange(0.0, 30.0, "the release time in s"),
    "count": ParameterRange(0.0, 100.0, "the load change to release at (an integer)"),
}


def parse_parameter(name: str) -> tuple[str, float | None]:
    """``NAME`` or ``NAME@VALUE`` → (NAME, VALUE or None), VALUE a plain decimal number inside
    ``PARAMETER_RANGES[NAME]``; anything else raises ValueError naming the policy and the range."""
    base, at, value = name.partition("@")
    if base not in BASELINES:
        raise ValueError(f"policy must be one of {BASELINES} (optionally NAME@VALUE), got {name!r}")
    if not at:
        return base, None
    if base not in PARAMETER_RANGES:
        raise ValueError(f"policy {name!r}: {base!r} has no parameter; NAME@VALUE is for {list(PARAMETER_RANGES)}")
    lo, hi, meaning = PARAMETER_RANGES[base]
    allowed = f"{meaning}, a number in ({lo:g}, {hi:g})"
    try:
        if "_" in value or value != value.strip():  # float() would read "1_0" as 10
            raise ValueError
        parameter = float(value)
    except ValueError:
        raise ValueError(f"policy {name!r}: the value after '@' must be {allowed}, got {value!r}") from None
    if not (math.isfinite(parameter) and lo < parameter < hi):
        raise ValueError(f"policy {name!r}: the value after '@' must be {allowed}, got {value!r}")
    return base, parameter


def make_baseline(name: str) -> ReleasePolicy:
    """A policy by name; ``NAME@VALUE`` overrides its tuned parameter (``threshold@0.45``: Δf in N;
    ``load-share@0.5``: the load fraction; ``gmm-bayes@0.97``, ``gmm-ml@0.9``: the threshold th;
    ``clock@2.5``: the release time in s; ``count@2``: the load change to release at).
    ``gmm-bayes-k4`` is the GMM–Bayes rule on the mixtures with the paper's K = 4 (pull) and 5
    (other) components instead of the BIC's choice.  Each value must lie inside its ``PARAMETER_RANGES`` interval."""
    from baselines.gmm_bayes import PAPER_K_MODEL_FILE, GmmBayesPolicy, load_model
    from baselines.rules import LoadChangeThreshold, LoadShare, NeverRelease, ReleaseAtCount, ReleaseAtTime

    base, parameter = parse_parameter(name)
    if base == "never":
        policy = NeverRelease()
    elif base == "threshold":
        policy = LoadChangeThreshold() if parameter is None else LoadChangeThreshold(threshold_N=parameter)
    elif base == "load-share":
        policy = LoadShare() if parameter is None else LoadShare(fraction=parameter)
    elif base == "clock":
        policy = ReleaseAtTime() if parameter is None else ReleaseAtTime(time_s=parameter)
    elif base == "count":
        if parameter is not None and parameter != int(parameter):
            raise ValueError(f"policy {name!r}: count@K needs an integer K in [1, 99]")
        policy = ReleaseAtCount() if parameter is None else ReleaseAtCount(count=int(parameter))
    elif base == "gmm-bayes-k4":
        model = load_model(PAPER_K_MODEL_FILE)
        policy = GmmBayesPolicy(model if parameter is None else model.with_thresholds(posterior=parameter))
    elif base == "gmm-bayes":
        model = load_model()
        policy = GmmBayesPolicy(model if parameter is None else model.with_thresholds(posterior=parameter))
    else:
        model = load_model()
        policy = GmmBayesPolicy(model if parameter is None else model.with_thresholds(ml=parameter), recursive=False)
    policy.name = name
    return policy
