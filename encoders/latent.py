"""The ``latent`` observation mode: the env's frame encoded by the autoencoder.

Each step draws the env's frame and encodes it with the weights named by
``DrivingConfig.encoder`` (torch, no grad, one thread). On the SUMO roads the frame is the
front camera's (``hfbench.scenarios.render.camera``); on highway-env's scenarios it is
highway-env's own top-down view at the camera's size (``hfbench.scenarios.highway.
top_down_view``), and the weights must be ones trained on that view (``"highway"``). The
observation is float32 ``(latent_size,)`` in [-1, 1] (the encoder's tanh), with the speed
[m/s] appended when ``DrivingConfig.latent_include_speed`` is set (pixels do not show
speed; the paper's MDP leaves it out, so the default does too).

The scenarios' observation factory imports this class by name when an env asks for
``latent`` (``hfbench.scenarios.envs.observations.OBSERVATION_TYPES``); weights are checked
against the configured camera size, ``latent_size`` and the kind of frame when an env is
built (``EncoderWeightsError``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol

import gymnasium as gym
import numpy as np
import torch

from hfbench.encoders.autoencoder import check_frames, load_encoder
from hfbench.scenarios.render.shared_camera import camera_for

if TYPE_CHECKING:
    from hfbench.scenarios.envs.driving_env import DrivingEnv
    from hfbench.scenarios.highway.adapter import HighwayDrivingEnv


class FrameSource(Protocol):
    """Where an env's frames come from: the env's current state drawn, (H, W, 3) uint8.

    ``view_config`` is highway-env's view's settings (what highway-env weights record), or
    ``None`` for the SUMO camera (``DrivingConfig.camera`` describes it).
    """

    view_config: dict[str, Any] | None

    def frame(self, env: DrivingEnv) -> np.ndarray:
        """The frame of the env's current state."""

    def close(self) -> None:
        """Free what drawing holds."""


class CameraFrames:
    """The SUMO roads' front camera (a pybullet scene, shared where there is no traffic)."""

    view_config: dict[str, Any] | None = None

    def __init__(self, env: DrivingEnv) -> None:
        # Without traffic every env of this road and camera renders from one scene.
        self.renderer = camera_for(env.road, env.config.camera, env.scenario.vehicles)

    def frame(self, env: DrivingEnv) -> np.ndarray:
        """The camera frame from the car's pose."""
        state = env.privileged_state()
        return self.renderer.render(state.x, state.y, state.heading, state.vehicles)

    def close(self) -> None:
        """Free the pybullet client, or this env's lease on the shared one."""
        self.renderer.close()


class HighwayFrames:
    """highway-env's top-down view of a ``HighwayDrivingEnv``, at the camera's size."""

    def __init__(self, env: HighwayDrivingEnv) -> None:
        from hfbench.scenarios.highway.top_down_view import TopDownView

        cam = env.config.camera
        self.view = TopDownView(env.highway, cam.height, cam.width)
        self.view_config: dict[str, Any] | None = self.view.config

    def frame(self, env: DrivingEnv) -> np.ndarray:
        """highway-env's view of its current state."""
        return self.view.frame()

    def close(self) -> None:
        """Drop the view."""
        self.view.close()


def frame_source(env: DrivingEnv) -> FrameSource:
    """The frames of an env: highway-env's view on its scenarios, the camera elsewhere."""
    from hfbench.scenarios.highway.adapter import HighwayDrivingEnv

    return HighwayFrames(env) if isinstance(env, HighwayDrivingEnv) else CameraFrames(env)


class LatentObservation:
    """``[latent (latent_size) in [-1, 1], speed [m/s] if included]``, float32."""

    def __init__(self, env: DrivingEnv) -> None:
        cfg = env.config
        cam = cfg.camera
        self.source = frame_source(env)
        view = self.source.view_config
        camera = cam if view is None else None  # highway-env's view has no camera
        try:
            self.encoder = load_encoder(
                cfg.encoder, (cam.height, cam.width), cfg.latent_size, camera
            )
            check_frames(self.encoder.metadata, cfg.encoder, view)
        except BaseException:
            self.source.close()  # refused weights leave no scene held (shared_camera)
            raise
        self.include_speed = cfg.latent_include_speed
        n = cfg.latent_size
        low = np.full(n + self.include_speed, -1.0, dtype=np.float32)
        high = np.full(n + self.include_speed, 1.0, dtype=np.float32)
        if self.include_speed:
            low[-1], high[-1] = 0.0, cfg.car.max_speed
        self.space = gym.spaces.Box(low, high, dtype=np.float32)

    @property
    def renderer(self) -> Any:
        """The SUMO camera's renderer (``None`` where the frames are highway-env's view)."""
        return getattr(self.source, "renderer", None)

    def frame(self, env: DrivingEnv) -> np.ndarray:
        """The env's frame (H, W, 3) uint8 of its current state."""
        return self.source.frame(env)

    def observe(self, env: DrivingEnv) -> np.ndarray:
        """Draw, encode and (optionally) append the speed."""
        frame = self.frame(env)
        threads = torch.get_num_threads()
        if threads != 1:  # batch-1 inference is fastest on one thread; restore the caller's
            torch.set_num_threads(1)
        try:
            z = self.encoder.encode(frame)
        finally:
            if threads != 1:
                torch.set_num_threads(threads)
        if self.include_speed:
            z = np.append(z, np.float32(env.privileged_state().speed))
        return z.astype(np.float32, copy=False)

    def close(self) -> None:
        """Free what drawing the frames holds."""
        self.source.close()
