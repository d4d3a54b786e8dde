"""Latent observations of a whole batch from one encoder forward per step.

Each driving env in ``latent`` mode renders and encodes its own frame inside ``step`` and
``reset`` (``hfbench.encoders.latent.LatentObservation``), one image at a time. In a batch
that observation model is swapped for a deferred one that returns a placeholder; the trainer
then renders every env's frame and encodes them all in one forward pass.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from hfbench.encoders.autoencoder import to_tensor


class _DeferredObservation:
    """Stands in for an env's observation model: same space, observation filled in later."""

    def __init__(self, model: Any) -> None:
        self.model = model
        self.space = model.space
        self._placeholder = np.zeros(model.space.shape, dtype=np.float32)

    def observe(self, env: Any) -> np.ndarray:
        return self._placeholder

    def close(self) -> None:
        self.model.close()


class BatchedLatent:
    """Renders the frames of many latent-mode driving envs and encodes them together.

    Args:
        envs: The batch's envs (``DrivingEnv`` in ``latent`` mode, possibly wrapped); their
            observation models are replaced by deferred ones.
        device: Where the encoder runs.
    """

    def __init__(self, envs: list[Any], device: torch.device | str = "cpu") -> None:
        self.envs = [env.unwrapped for env in envs]
        self.models = []
        for env in self.envs:
            # DrivingEnv keeps its observation model in _obs_model (scenarios/envs/driving_env.py);
            # swapping it is the one way to take the encoding out of step() and reset().
            model = env._obs_model
            env._obs_model = _DeferredObservation(model)
            self.models.append(model)
        self.device = torch.device(device)
        self.network = self.models[0].encoder.model.to(self.device).eval()
        self.include_speed = self.models[0].include_speed

    def frame(self, index: int) -> tuple[np.ndarray, float]:
        """Env ``index``'s camera frame (H, W, 3) uint8 and its speed [m/s], now."""
        env = self.envs[index]
        return self.models[index].frame(env), float(env.privileged_state().speed)

    def encode(self, frames: list[tuple[np.ndarray, float]]) -> np.ndarray:
        """Observations (len(frames), obs_dim) float32 of frames from ``frame``, in one
        encoder forward."""
        images = np.stack([f for f, _ in frames])
        with torch.inference_mode():
            z = self.network.encode(to_tensor(images).to(self.device)).float().cpu().numpy()
        if self.include_speed:
            speeds = np.array([[s] for _, s in frames], dtype=np.float32)
            z = np.concatenate([z, speeds], axis=1)
        return z.astype(np.float32, copy=False)
