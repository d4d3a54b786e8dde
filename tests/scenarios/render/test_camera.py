"""The pybullet front camera: determinism, geometry of the image, the ``camera`` env."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from hfbench.scenarios.envs.driving_env import DrivingConfig, DrivingEnv
from hfbench.scenarios.render.camera import (
    CAMERA_BUFFER_CAP,
    GROUND_RGBA,
    ROAD_RGBA,
    VEHICLE_RGBA,
    CameraConfig,
    RoadRenderer,
    replay_bytes,
)
from hfbench.scenarios.road.centre_line import Road

# A straight two-way strip along +x: one lane of 3.5 m.
STRAIGHT = Road(np.array([[0.0, 0.0], [400.0, 0.0]]), lane_width=3.5, closed=False)


def _mask(img: np.ndarray, rgba: tuple, tol: int = 12) -> np.ndarray:
    """Pixels (H, W) within ``tol`` of a scene colour (lighting from above: full albedo)."""
    target = np.array(rgba[:3]) * 255.0
    return np.all(np.abs(img.astype(float) - target) <= tol, axis=-1)


@pytest.fixture(scope="module")
def straight() -> RoadRenderer:
    renderer = RoadRenderer(STRAIGHT, CameraConfig(), vehicles_max=2)
    yield renderer
    renderer.close()


def test_same_pose_gives_the_same_image(straight: RoadRenderer) -> None:
    a = straight.render(50.0, 0.3, 0.05)
    straight.render(120.0, -1.0, -0.2)  # something else in between
    b = straight.render(50.0, 0.3, 0.05)
    assert a.shape == (64, 64, 3) and a.dtype == np.uint8
    np.testing.assert_array_equal(a, b)
    other = RoadRenderer(STRAIGHT)  # a second client renders the same pixels
    try:
        np.testing.assert_array_equal(a, other.render(50.0, 0.3, 0.05))
    finally:
        other.close()


def test_road_fills_a_plausible_band_on_a_straight(straight: RoadRenderer) -> None:
    img = straight.render(50.0, 0.0, 0.0)
    road = _mask(img, ROAD_RGBA)
    ground = _mask(img, GROUND_RGBA)
    lower = road[32:].mean()
    # Measured 0.54 with the default camera: the lane fills about half of the lower
    # half, grass the rest; the top rows are sky (no road, no grass).
    assert 0.35 < lower < 0.75, lower
    assert ground[32:].mean() > 0.15
    assert not road[:8].any() and not ground[:8].any()
    cols = np.flatnonzero(road[-1])
    assert abs(0.5 * (cols.min() + cols.max()) - 31.5) <= 2.0  # centred on the road
    assert road[-1].sum() > road[40].sum()  # wider near the car (perspective)


def _centroid(img: np.ndarray) -> float:
    cols = np.nonzero(_mask(img, ROAD_RGBA)[32:])[1]
    return float(cols.mean())


def test_yawing_left_moves_the_road_right(straight: RoadRenderer) -> None:
    base = _centroid(straight.render(50.0, 0.0, 0.0))
    left = _centroid(straight.render(50.0, 0.0, 0.15))
    right = _centroid(straight.render(50.0, 0.0, -0.15))
    assert left > base + 3.0 and right < base - 3.0, (left, base, right)


def test_a_lateral_offset_to_the_left_moves_the_road_right(straight: RoadRenderer) -> None:
    base = _centroid(straight.render(50.0, 0.0, 0.0))
    assert _centroid(straight.render(50.0, 1.0, 0.0)) > base + 2.0
    assert _centroid(straight.render(50.0, -1.0, 0.0)) < base - 2.0


def test_vehicles_appear_and_park(straight: RoadRenderer) -> None:
    ahead = np.array([[65.0, 0.0, 0.0, 10.0]])
    with_car = _mask(straight.render(50.0, 0.0, 0.0, ahead), VEHICLE_RGBA, tol=40)
    without = _mask(straight.render(50.0, 0.0, 0.0), VEHICLE_RGBA, tol=40)
    assert with_car.sum() >= 4 and not without.any()


def test_cpu_machine_uses_tiny_renderer(straight: RoadRenderer) -> None:
    if straight.backend.startswith("EGL"):
        pytest.skip("an EGL device is present")
    assert straight.backend == "TinyRenderer (CPU)"


def test_camera_config_is_validated() -> None:
    with pytest.raises(ValueError, match="pitch"):
        CameraConfig(pitch=-95.0)
    with pytest.raises(ValueError, match="renderer"):
        RoadRenderer(STRAIGHT, CameraConfig(renderer="vulkan"))


@pytest.mark.parametrize("name", ["curvy_loop", "highway_traffic"])
def test_camera_env_passes_check_env(name: str) -> None:
    env = DrivingEnv(name, DrivingConfig(obs="camera", max_steps=20))
    try:
        assert env.observation_space == gym.spaces.Box(0, 255, (64, 64, 3), np.uint8)
        check_env(env, skip_render_check=True)
        obs, _ = env.reset(seed=0)
        assert obs.shape == (64, 64, 3) and obs.dtype == np.uint8
    finally:
        env.close()


def test_camera_env_is_deterministic() -> None:
    a = DrivingEnv("urban_grid", DrivingConfig(obs="camera"))
    b = DrivingEnv("urban_grid", DrivingConfig(obs="camera"))
    oa, _ = a.reset(seed=3)
    ob, _ = b.reset(seed=3)
    act = np.array([0.1, 0.0], dtype=np.float32)
    for _ in range(5):
        np.testing.assert_array_equal(oa, ob)
        oa, *_ = a.step(act)
        ob, *_ = b.step(act)
    a.close()
    b.close()


def test_replay_buffer_size_of_the_camera_mode() -> None:
    from stable_baselines3.common.buffers import ReplayBuffer

    obs = gym.spaces.Box(0, 255, (64, 64, 3), np.uint8)
    act = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    buf = ReplayBuffer(100, obs, act, device="cpu")
    stored = sum(
        getattr(buf, k).nbytes
        for k in ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")
    )
    assert replay_bytes(obs, act, 100) == stored
    assert replay_bytes(obs, act, 1) == 2 * 12_288 + 8 + 12
    assert replay_bytes(obs, act, CAMERA_BUFFER_CAP) < 1.3e9
    assert math.isclose(replay_bytes(obs, act, 1_000_000) / 1e9, 24.6, rel_tol=0.01)
