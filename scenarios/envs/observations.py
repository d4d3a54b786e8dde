"""Observation modes of the driving env: one explicit factory from a mode name to its model.

As highway-env's ``observation_factory``, ``observation_factory(env, mode)`` is the one place
that maps a name (``DrivingConfig.obs``) to a class. The table holds the class's import path
as data, and the factory imports it only when an env asks for that mode, so that:

* ``truth`` needs nothing beyond the env; ``camera`` loads pybullet only when used;
* ``latent`` lives in ``hfbench.encoders.latent``: the encoder is a layer above the
  scenarios, which never import it (``docs/architecture.md``). The scenarios layer names the
  class by its import path, as a Gymnasium entry point names an env, and the import happens
  at run time, when the encoders package is installed beside it.

An observation model reads the env through its public surface only (``env.config``,
``env.road``, ``env.scenario``, ``env.privileged_state()``). To add a mode, write a class with
``space`` and ``observe(env)`` (and ``close()`` if it holds resources), and add its import
path to ``OBSERVATION_TYPES``.
"""

from __future__ import annotations

import importlib
import math
from typing import TYPE_CHECKING, Any, Protocol

import gymnasium as gym
import numpy as np

from hfbench.scenarios.common.scalar import clamp

if TYPE_CHECKING:
    from hfbench.scenarios.envs.driving_env import DrivingEnv

MAX_LATERAL_OBS = 50.0  # [m] bound of the lateral offset in the truth observation
MAX_CURVATURE_OBS = 2.0  # [1/m] bound of the curvature preview

# Mode name -> "module:Class" of its observation model, imported on first use.
OBSERVATION_TYPES: dict[str, str] = {
    "truth": "hfbench.scenarios.envs.observations:TruthObservation",
    "truth_scaled": "hfbench.scenarios.envs.observations:ScaledTruthObservation",
    "camera": "hfbench.scenarios.render.camera:CameraObservation",
    "latent": "hfbench.encoders.latent:LatentObservation",
}


class ObservationModel(Protocol):
    """An observation mode: its space and how to read it from the env."""

    space: gym.spaces.Space

    def observe(self, env: DrivingEnv) -> Any:
        """The observation of the env's current state."""


def observation_factory(env: DrivingEnv, mode: str) -> ObservationModel:
    """The observation model of ``mode`` for ``env`` (built once per env).

    Args:
        env: The env, with road, scenario and config set.
        mode: A key of ``OBSERVATION_TYPES``.

    Raises:
        ValueError: Unknown mode, or its module is not installed.
    """
    if mode not in OBSERVATION_TYPES:
        known = ", ".join(OBSERVATION_TYPES)
        raise ValueError(f"observation mode {mode!r} not available (have: {known})")
    module_name, _, class_name = OBSERVATION_TYPES[mode].partition(":")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as error:
        raise ValueError(f"observation mode {mode!r} needs {error.name}, not installed") from None
    return getattr(module, class_name)(env)


class TruthObservation:
    """``[lateral [m], heading error [rad], speed [m/s], curvature ahead [1/m] ...]``."""

    def __init__(self, env: DrivingEnv) -> None:
        n = len(env.config.preview_distances)
        k = MAX_CURVATURE_OBS
        low = np.array([-MAX_LATERAL_OBS, -math.pi, 0.0] + [-k] * n, dtype=np.float32)
        high = np.array([MAX_LATERAL_OBS, math.pi, env.car.max_speed] + [k] * n, dtype=np.float32)
        self.space = gym.spaces.Box(low, high, dtype=np.float32)
        self._preview = tuple(float(d) for d in env.config.preview_distances)

    def observe(self, env: DrivingEnv) -> np.ndarray:
        """The road-relative state of the car, clipped to the space."""
        state = env.privileged_state()
        k = MAX_CURVATURE_OBS
        preview = [clamp(state.road.curvature_fast(state.s + d), -k, k) for d in self._preview]
        lateral = clamp(state.lateral, -MAX_LATERAL_OBS, MAX_LATERAL_OBS)
        return np.array([lateral, state.heading_error, state.speed, *preview], dtype=np.float32)


# Typical magnitudes of the truth features: each scaled feature is about ±1 over its usual
# range (the road's edge, a 0.5 rad heading error, the cruise speed, the tightest catalogue
# curve of 25 m radius), so no unit dominates the network's first layer.
HEADING_SCALE = 0.5  # [rad]
CURVATURE_SCALE = 1.0 / 25.0  # [1/m]


class ScaledTruthObservation:
    """The truth observation with every feature divided by its typical magnitude.

    ``[lateral / half road width, heading error / 0.5 rad, speed / cruise speed,
    curvature ahead × 25 m ...]``, dimensionless; the space's bounds are the truth mode's,
    scaled the same way. The features of the plain ``truth`` mode mix metres, radians, m/s
    and 1/m: the speed (about 10) is hundreds of times the curvature (about 0.04).
    """

    def __init__(self, env: DrivingEnv) -> None:
        self._truth = TruthObservation(env)
        half_width = 0.5 * (env.road.left_width + env.road.right_width)
        n = len(env.config.preview_distances)
        self._scale = np.array(
            [half_width, HEADING_SCALE, env.cruise_speed] + [CURVATURE_SCALE] * n,
            dtype=np.float32,
        )
        space = self._truth.space
        self.space = gym.spaces.Box(
            space.low / self._scale, space.high / self._scale, dtype=np.float32
        )

    def observe(self, env: DrivingEnv) -> np.ndarray:
        """The truth observation, scaled and clipped to the space."""
        scaled = self._truth.observe(env) / self._scale
        return np.clip(scaled, self.space.low, self.space.high).astype(np.float32)
