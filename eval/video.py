"""``handover video``: one episode of a scenario, rendered headless, written as a video."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

FRAME_EVERY_SAMPLES = 4  # 100 Hz sensor samples -> 25 frames per second


def write_video(scenario_path: Path, out_path: Path, release_at_s: float | None = None, seed: int = 0) -> dict:
    """Play the scenario in ``scenario_path`` (a JSON scenario) with a release at ``release_at_s``
    (or none) and write every 4th sample's frame to ``out_path`` at 25 fps."""
    import imageio.v2 as imageio

    from handover_gym.env import ShadowHandoverEnv
    from handover_gym.scenarios import Scenario

    scenario = Scenario.from_dict(json.loads(Path(scenario_path).read_text()))
    env = ShadowHandoverEnv(render_mode="rgb_array", width=640, height=480)
    obs, info = env.reset(seed=seed, options={"scenario": scenario})
    out_path.parent.mkdir(parents=True, exist_ok=True)
    frames = 0
    with imageio.get_writer(out_path, fps=env.metadata["render_fps"]) as writer:
        writer.append_data(env.render())
        for k in range(1, 100_000):
            action = int(release_at_s is not None and info["time_s"] >= release_at_s)
            obs, reward, terminated, truncated, info = env.step(np.int64(action))
            if k % FRAME_EVERY_SAMPLES == 0 or terminated or truncated:
                writer.append_data(env.render())
                frames += 1
            if terminated or truncated:
                break
    env.close()
    return {"video": str(out_path), "frames": frames, "outcome": info.get("outcome"),
            "truncation_reason": info.get("truncation_reason")}
