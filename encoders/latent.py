"""The ``latent`` observation mode: the camera frame encoded by the autoencoder.

Each step renders the front camera (``hfbench.scenarios.render.camera``) and encodes the frame
with the weights named by ``DrivingConfig.encoder`` (torch, no grad, one thread). The
observation is float32 ``(latent_size,)`` in [-1, 1] (the encoder's tanh), with the
speed [m/s] appended when ``DrivingConfig.latent_include_speed`` is set (pixels do not
show speed; the paper's MDP leaves it out, so the default does too).

The scenarios' observation factory imports this class by name when an env asks for
``latent`` (``hfbench.scenarios.envs.observations.OBSERVATION_TYPES``); weights are checked
against the configured camera size and ``latent_size`` when an env is built
(``EncoderWeightsError``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import gymnasium as gym
import numpy as np
import torch

from hfbench.encoders.autoencoder import load_encoder
from hfbench.scenarios.render.shared_camera import camera_for

if TYPE_CHECKING:
    from hfbench.scenarios.envs.driving_env import DrivingEnv


class LatentObservation:
    """``[latent (latent_size) in [-1, 1], speed [m/s] if included]``, float32."""

    def __init__(self, env: DrivingEnv) -> None:
        cfg = env.config
        cam = cfg.camera
        self.encoder = load_encoder(cfg.encoder, (cam.height, cam.width), cfg.latent_size, cam)
        # Without traffic every env of this road and camera renders from one scene.
        self.renderer = camera_for(env.road, cam, env.scenario.vehicles)
        self.include_speed = cfg.latent_include_speed
        n = cfg.latent_size
        low = np.full(n + self.include_speed, -1.0, dtype=np.float32)
        high = np.full(n + self.include_speed, 1.0, dtype=np.float32)
        if self.include_speed:
            low[-1], high[-1] = 0.0, cfg.car.max_speed
        self.space = gym.spaces.Box(low, high, dtype=np.float32)

    def frame(self, env: DrivingEnv) -> np.ndarray:
        """The camera frame (H, W, 3) uint8 of the env's current state."""
        state = env.privileged_state()
        return self.renderer.render(state.x, state.y, state.heading, state.vehicles)

    def observe(self, env: DrivingEnv) -> np.ndarray:
        """Render, encode and (optionally) append the speed."""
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
        """Free the pybullet client, or this env's lease on the shared one."""
        self.renderer.close()
