"""Figs. 3 and 5 of the paper, reproduced from an episode of the environment.

- Fig. 3 (``rotation-forces``): the base-frame contact forces ᴮf_j of each finger during a
  clockwise rotation under the effort controller, the controller's reference (the settled grasp's
  reading, horizontal lines) and the perturbation's start and end (vertical lines).  No release.
- Fig. 5 (``rotation-then-pull``): the fingertip-frame forces ᴱf_j during a rotation followed by
  a pull, with the GMM–Bayes rule deciding; the rotation's start and end and the release marked.

Forces are the BioTac estimates (what the paper plots), read from the ``features`` observation.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from handover_gym.objects import ObjectSpec
from handover_gym.observations import F_B, F_E, FORCE_SCALE_N
from handover_gym.scenarios import PerturbationEvent, Scenario

ROTATION = PerturbationEvent("rotate_cw", start=0.5, duration=1.0, magnitude=0.05)
FIG3_SCENARIO = Scenario(ObjectSpec("cube"), (ROTATION,), duration=3.0)
# v1: the pull takes 4 N over 0.5 s, inside the paper protocol's load transfers (0.3-0.8 s); over
# v0's 1 s the refitted GMM-Bayes does not detect it (measured: missed handover)
FIG5_SCENARIO = Scenario(ObjectSpec("cube"), (ROTATION, PerturbationEvent("pull", 2.0, 0.5, 4.0)), duration=4.5)
FINGER_LABELS = ("thumb", "first finger", "middle finger")


def _episode(scenario: Scenario, policy, seed: int = 0) -> dict:
    from handover_gym.env import ShadowHandoverEnv

    env = ShadowHandoverEnv()
    obs, info = env.reset(seed=seed, options={"scenario": scenario})
    policy.reset()
    times, f_E, f_B = [info["time_s"]], [obs[F_E]], [obs[F_B]]
    reference_B = obs[F_B].reshape(3, 3) * FORCE_SCALE_N
    while True:
        obs, _, terminated, truncated, info = env.step(policy.act(obs))
        times.append(info["time_s"])
        f_E.append(obs[F_E])
        f_B.append(obs[F_B])
        if terminated or truncated:
            break
    env.close()
    return {"time_s": np.array(times), "f_E": np.array(f_E).reshape(-1, 3, 3) * FORCE_SCALE_N,
            "f_B": np.array(f_B).reshape(-1, 3, 3) * FORCE_SCALE_N, "reference_B": reference_B,
            "outcome": info.get("outcome"), "truncation_reason": info.get("truncation_reason")}


def _plot(time_s, forces, title, frame, out_png, verticals, references=None):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    colours = ("tab:red", "tab:green", "tab:blue")
    for j, ax in enumerate(axes):
        for k, axis in enumerate("xyz"):
            ax.plot(time_s, forces[:, j, k], color=colours[k], label=f"${frame}f_{axis}$")
            if references is not None:
                ax.axhline(references[j, k], color=colours[k], linestyle=":", linewidth=1)
        for t, style in verticals:
            ax.axvline(t, color="black", linestyle=style, linewidth=1)
        ax.set_ylabel(f"{FINGER_LABELS[j]} (N)")
    axes[0].legend(loc="upper right", fontsize=8, ncol=3)
    axes[0].set_title(title)
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)


def write_rotation_forces(out_dir: Path) -> dict:
    from baselines.rules import NeverRelease

    out_dir.mkdir(parents=True, exist_ok=True)
    ep = _episode(FIG3_SCENARIO, NeverRelease())
    _plot(ep["time_s"], ep["f_B"], "Fig. 3: base-frame forces, clockwise rotation (effort controller)", "^B",
          out_dir / "rotation_forces.png", [(ROTATION.start, "-"), (ROTATION.end, "-")], ep["reference_B"])
    during = (ep["time_s"] >= ROTATION.start) & (ep["time_s"] <= ROTATION.end)
    deviation = np.linalg.norm(ep["f_B"][during] - ep["reference_B"], axis=2).max(axis=0)
    summary = {"max_deviation_from_reference_N": deviation.tolist(), "outcome": ep["outcome"]}
    (out_dir / "rotation_forces.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def write_rotation_then_pull(out_dir: Path) -> dict:
    from eval.policies import make_policy

    out_dir.mkdir(parents=True, exist_ok=True)
    ep = _episode(FIG5_SCENARIO, make_policy("gmm-bayes"))
    release = (ep["outcome"] or {}).get("release_time_s")
    verticals = [(ROTATION.start, "-"), (ROTATION.end, "-")] + ([(release, "--")] if release is not None else [])
    _plot(ep["time_s"], ep["f_E"], "Fig. 5: fingertip-frame forces, rotation then pull (GMM–Bayes; dashed: release)",
          "^E", out_dir / "rotation_then_pull.png", verticals)
    summary = {"outcome": ep["outcome"], "pull_onset_s": FIG5_SCENARIO.pull.start}
    (out_dir / "rotation_then_pull.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary
