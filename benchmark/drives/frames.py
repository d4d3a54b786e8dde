"""Camera frames of a scripted drive, and the mp4 of frames beside their reconstructions
(``hfbench render`` and ``hfbench drive --video``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

VIDEO_FPS = 10.0  # [frames/s] one frame per env step of 0.1 s: real time


def drive_frames(scenario: str, frames: int, seed: int) -> np.ndarray:
    """The ``latent`` mode's frames (frames, H, W, 3) uint8 of pure pursuit driving
    ``scenario``: the front camera's, or on a highway-env scenario highway-env's own view at
    the camera's size (``hfbench.scenarios.highway.top_down_view``)."""
    import hfbench.scenarios.render.camera  # noqa: F401 - registers the camera mode
    from hfbench.oracles.controllers.pure_pursuit import PurePursuit
    from hfbench.oracles.controllers.speed_keeper import SpeedKeeper
    from hfbench.scenarios.envs.driving_env import DrivingConfig, DrivingEnv
    from hfbench.scenarios.envs.driving_spec import load_spec
    from hfbench.scenarios.envs.highway_tracks import is_highway

    env: DrivingEnv
    view = None
    if is_highway(scenario):
        from hfbench.scenarios.highway.adapter import HighwayDrivingEnv
        from hfbench.scenarios.highway.top_down_view import TopDownView

        env = HighwayDrivingEnv(scenario, DrivingConfig(obs="kinematics"))
        view = TopDownView(env.highway, env.config.camera.height, env.config.camera.width)
    else:
        env = DrivingEnv(load_spec(scenario), DrivingConfig(obs="camera"))
    steer, speed = PurePursuit(), SpeedKeeper()
    out: list[np.ndarray] = []
    try:
        obs, _ = env.reset(seed=seed)
        while len(out) < frames:
            out.append(obs if view is None else view.frame())
            state = env.privileged_state()
            action = np.array([steer.steer(state), speed.throttle(state)], dtype=np.float32)
            obs, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                obs, _ = env.reset()
    finally:
        env.close()
    return np.stack(out)


def write_video(path: Path, frames: np.ndarray, recon: np.ndarray, scale: int) -> None:
    """mp4 (H.264, ``hfbench.scenarios.render.video``) of ``frames`` beside ``recon`` (both
    (N, H, W, 3) uint8 RGB), upscaled.

    Raises:
        UserError: The file cannot be written.
    """
    import cv2

    from hfbench.scenarios.render.video import VideoWriter

    n, h, w, _ = frames.shape
    size = (2 * w * scale, h * scale)
    with VideoWriter(path, VIDEO_FPS) as writer:
        for k in range(n):
            pair = np.hstack([frames[k], recon[k]])
            writer.write(cv2.resize(pair, size, interpolation=cv2.INTER_NEAREST))
