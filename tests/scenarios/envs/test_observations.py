"""The observation factory: one table of modes, imported lazily, read from public state."""

from __future__ import annotations

import importlib
import subprocess
import sys

import numpy as np
import pytest

from hfbench.scenarios.envs.driving_env import DrivingConfig, DrivingEnv
from hfbench.scenarios.envs.observations import (
    MAX_LATERAL_OBS,
    OBSERVATION_TYPES,
    observation_factory,
)


def test_every_mode_names_a_class_with_space_and_observe():
    for mode, path in OBSERVATION_TYPES.items():
        module, _, name = path.partition(":")
        cls = getattr(importlib.import_module(module), name)
        assert callable(getattr(cls, "observe", None)), mode


def test_unknown_mode_is_a_value_error_naming_the_known_ones():
    env = DrivingEnv("curvy_loop")
    with pytest.raises(ValueError, match="truth, truth_scaled, camera, latent"):
        observation_factory(env, "lidar")
    with pytest.raises(ValueError, match="lidar"):
        DrivingEnv("curvy_loop", DrivingConfig(obs="lidar"))
    env.close()


def test_truth_is_the_privileged_state_road_relative():
    env = DrivingEnv("curvy_loop", DrivingConfig(obs="truth"))
    obs, _ = env.reset(seed=3, options={"lateral": 0.4})
    for _ in range(5):
        state = env.privileged_state()
        preview = [state.road.curvature_fast(state.s + d) for d in env.config.preview_distances]
        expected = [state.lateral, state.heading_error, state.speed, *preview]
        np.testing.assert_array_equal(obs, np.array(expected, dtype=np.float32))
        obs, *_ = env.step(np.array([0.3, 0.5], dtype=np.float32))
    assert env.observation_space.contains(obs)
    assert env.observation_space.high[0] == MAX_LATERAL_OBS
    env.close()


def test_scaled_truth_is_the_truth_over_its_typical_magnitudes():
    truth = DrivingEnv("curvy_loop", DrivingConfig(obs="truth"))
    scaled = DrivingEnv("curvy_loop", DrivingConfig(obs="truth_scaled"))
    obs, _ = truth.reset(seed=4, options={"lateral": 0.6})
    obs_scaled, _ = scaled.reset(seed=4, options={"lateral": 0.6})
    half_width = 0.5 * (truth.road.left_width + truth.road.right_width)
    scale = [half_width, 0.5, truth.cruise_speed] + [1 / 25.0] * 4
    for _ in range(5):
        np.testing.assert_allclose(obs_scaled, obs / np.array(scale, np.float32), rtol=1e-6)
        assert scaled.observation_space.contains(obs_scaled)
        action = np.array([0.2, 0.1], dtype=np.float32)
        obs, *_ = truth.step(action)
        obs_scaled, *_ = scaled.step(action)
    assert obs_scaled[2] == pytest.approx(obs[2] / truth.cruise_speed)  # speed: about 1


def test_a_truth_env_imports_neither_camera_nor_encoders():
    code = (
        "import sys, hfbench; from hfbench.scenarios.envs.driving_env import DrivingEnv; "
        "DrivingEnv('curvy_loop').reset(seed=0); "
        "print(sorted(m for m in sys.modules if m.split('.')[:3] in "
        "(['hfbench', 'scenarios', 'camera'], ['hfbench', 'encoders'], ['pybullet'], ['torch'])"
        " or m.startswith('hfbench.encoders')))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip() == "[]"
