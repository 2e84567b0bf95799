"""``handover sensor-report``: how far the BioTac pipeline's force estimate is from the truth.

Every paper object is held by the effort controller (fed by the BioTac estimate) through each of
the paper's perturbation types in turn (Sec. III: rotations both ways, lateral pushes, pushes into
the palm, up/down, and a pull).  At every sensor sample in which a finger's skin touches the object,
the estimate (paper Eq. 1-2, converted to the palm frame) is compared with MuJoCo's true contact
force on that skin:

- direction error: the angle between estimated and true force (degrees);
- relative magnitude error: (|f̂| − |f|) / |f|.

``DIR/sensor_report.json`` holds, per finger, the median and 90th percentile of the direction error
and the median of the relative magnitude error (and its median absolute value), with the number
of samples; ``DIR/sensor_estimate_vs_truth.png`` plots one finger's estimate against the truth
over one episode.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from handover_gym.hand import BIOTAC_FINGERS
from handover_gym.objects import PAPER_SHAPES, ObjectSpec
from handover_gym.scenarios import TORQUE_EVENTS, PerturbationEvent
from handover_gym.sensing import BioTacForceSource
from handover_gym.session import GraspSession

REPORT_EVENTS = ("rotate_cw", "rotate_ccw", "lateral_left", "lateral_right", "push", "up", "down", "pull")
EPISODE_S = 2.5
MIN_TRUE_FORCE_N = 0.05  # below this a "contact" is a graze; its direction is not defined


def _event(event_type: str) -> PerturbationEvent:
    magnitude = 0.05 if event_type in TORQUE_EVENTS else (4.0 if event_type == "pull" else 2.0)
    return PerturbationEvent(event_type, start=0.5, duration=1.0, magnitude=magnitude)


def run_episode(session: GraspSession, event_type: str, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(time (n,), estimated forces (n, 3, 3), true forces (n, 3, 3)), palm frame, N."""
    source = session.force_source
    session.reset(np.random.default_rng(seed), [_event(event_type)])
    times, estimated, true = [], [], []
    for _ in range(round(EPISODE_S / 0.01)):
        times.append(session.time_s)
        true.append(session.world.contact_forces_B())  # the state the sensor samples in this step
        session.step()
        estimated.append(source.last_estimate.forces_B)
    return np.array(times), np.array(estimated), np.array(true)


def error_statistics(estimated_B: np.ndarray, true_B: np.ndarray) -> dict:
    """Direction and magnitude errors over the samples where the true force exceeds the floor."""
    true_norm = np.linalg.norm(true_B, axis=-1)
    est_norm = np.linalg.norm(estimated_B, axis=-1)
    touching = true_norm > MIN_TRUE_FORCE_N
    cosine = (estimated_B * true_B).sum(axis=-1) / np.maximum(est_norm * true_norm, 1e-12)
    angle_deg = np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0)))[touching]
    relative = ((est_norm - true_norm) / np.maximum(true_norm, 1e-12))[touching]
    return {
        "samples_in_contact": int(touching.sum()),
        "direction_error_median_deg": float(np.median(angle_deg)),
        "direction_error_p90_deg": float(np.percentile(angle_deg, 90)),
        "magnitude_error_median_rel": float(np.median(relative)),
        "magnitude_error_median_abs_rel": float(np.median(np.abs(relative))),
    }


def run_sensor_report(seed: int = 0) -> tuple[dict, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    estimated, true = [], []
    example = None
    for shape in PAPER_SHAPES:
        session = GraspSession(ObjectSpec(shape=shape), force_source=BioTacForceSource())
        for k, event_type in enumerate(REPORT_EVENTS):
            episode = run_episode(session, event_type, seed + k)
            estimated.append(episode[1])
            true.append(episode[2])
            if shape == "cube" and event_type == "rotate_cw":
                example = episode
    estimated_all, true_all = np.concatenate(estimated), np.concatenate(true)
    report = {
        "fingers": {finger: error_statistics(estimated_all[:, j], true_all[:, j])
                    for j, finger in enumerate(BIOTAC_FINGERS)},
        "all_fingers": error_statistics(estimated_all.reshape(-1, 3), true_all.reshape(-1, 3)),
        "episodes": len(PAPER_SHAPES) * len(REPORT_EVENTS),
        "objects": list(PAPER_SHAPES),
        "events": list(REPORT_EVENTS),
    }
    return report, example


def write_sensor_report(out_dir: Path) -> dict:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    report, (time_s, estimated, true) = run_sensor_report()
    finger = 1  # the first finger
    fig, axes = plt.subplots(4, 1, figsize=(7, 7), sharex=True)
    labels = ("$^Bf_x$", "$^Bf_y$", "$^Bf_z$", "$|f|$")
    for k, ax in enumerate(axes):
        if k < 3:
            est, tru = estimated[:, finger, k], true[:, finger, k]
        else:
            est, tru = np.linalg.norm(estimated[:, finger], axis=1), np.linalg.norm(true[:, finger], axis=1)
        ax.plot(time_s, tru, color="black", label="true")
        ax.plot(time_s, est, color="tab:orange", label="BioTac estimate (Eq. 1-2)")
        ax.axvspan(0.5, 1.5, color="0.92")
        ax.set_ylabel(f"{labels[k]} (N)")
    axes[0].legend(loc="upper right", fontsize=8)
    axes[0].set_title("First finger, cube, clockwise rotation (shaded): estimate vs truth")
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(out_dir / "sensor_estimate_vs_truth.png", dpi=110)
    plt.close(fig)
    (out_dir / "sensor_report.json").write_text(json.dumps(report, indent=2) + "\n")
    return report
