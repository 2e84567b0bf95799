"""Release policies that are not learned: the paper's GMM–Bayes rule (Algorithm 1) and simple rules.

Each implements ``handover_gym.policy.ReleasePolicy`` on the ``features`` observation (the
paper's signals; see ``handover_gym.observations``).  ``make_baseline`` builds one by name; the
lookup that also knows learned agents is ``eval.policies.make_policy``, above both this folder and
``train/``.
"""

from __future__ import annotations

from handover_gym.policy import ReleasePolicy

BASELINES = ("never", "threshold", "load-share", "gmm-bayes", "gmm-ml", "gmm-bayes-k4", "clock", "count")


def make_baseline(name: str) -> ReleasePolicy:
    """A policy by name; ``NAME@VALUE`` overrides its tuned parameter (``threshold@0.45``: Δf in N;
    ``load-share@0.5``: the load fraction; ``gmm-bayes@0.97``, ``gmm-ml@0.9``: the threshold th;
    ``clock@2.5``: the release time in s; ``count@2``: the load change to release at).
    ``gmm-bayes-k4`` is the GMM–Bayes rule on the mixtures with the paper's K = 4 (pull) and 5
    (other) components instead of the BIC's choice."""
    from baselines.gmm_bayes import PAPER_K_MODEL_FILE, GmmBayesPolicy, load_model
    from baselines.rules import LoadChangeThreshold, LoadShare, NeverRelease, ReleaseAtCount, ReleaseAtTime

    base, _, value = name.partition("@")
    if base not in BASELINES or (value and base == "never"):
        raise ValueError(f"policy must be one of {BASELINES} (optionally NAME@VALUE), got {name!r}")
    try:
        parameter = float(value) if value else None
    except ValueError:
        raise ValueError(f"policy {name!r}: the value after '@' must be a number") from None
    if base == "never":
        policy = NeverRelease()
    elif base == "threshold":
        policy = LoadChangeThreshold() if parameter is None else LoadChangeThreshold(threshold_N=parameter)
    elif base == "load-share":
        policy = LoadShare() if parameter is None else LoadShare(fraction=parameter)
    elif base == "clock":
        if parameter is not None and not 0.0 <= parameter <= 30.0:
            raise ValueError(f"policy {name!r}: clock@T needs a time T in [0, 30] s")
        policy = ReleaseAtTime() if parameter is None else ReleaseAtTime(time_s=parameter)
    elif base == "count":
        if parameter is not None and not (1 <= parameter <= 100 and parameter == int(parameter)):
            raise ValueError(f"policy {name!r}: count@K needs an integer K >= 1")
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
