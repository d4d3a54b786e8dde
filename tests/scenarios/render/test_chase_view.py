"""Render modes of the driving envs: the chase view, its camera inset, a headless window,
and a video recorded with Gymnasium's ``RecordVideo``."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import gymnasium as gym
import numpy as np
import pytest

import hfbench  # noqa: F401 - registers the env ids
from hfbench.oracles.controllers.pure_pursuit import PurePursuit
from hfbench.oracles.controllers.speed_keeper import SpeedKeeper
from hfbench.scenarios.envs.driving_env import DrivingConfig, DrivingEnv
from hfbench.scenarios.envs.driving_registration import DRIVING_ENV_IDS
from hfbench.scenarios.render import chase_view

W, H = chase_view.VIEW_WIDTH, chase_view.VIEW_HEIGHT
CAR_U, CAR_V = round(chase_view.CAR_ANCHOR[0] * W), round(chase_view.CAR_ANCHOR[1] * H)
STRAIGHT = {"s": 0.0, "lateral": 0.0, "heading_offset": 0.0}


def _close(pixel: np.ndarray, colour: tuple[int, int, int], tol: int = 12) -> bool:
    return bool(np.all(np.abs(pixel.astype(int) - colour) <= tol))


def _drive(env: gym.Env, steps: int) -> tuple[int, np.ndarray]:
    """Pure pursuit for up to ``steps`` steps; returns the steps taken and the last obs."""
    steer, speed = PurePursuit(), SpeedKeeper()
    obs = None
    for k in range(steps):
        state = env.unwrapped.privileged_state()
        action = np.array([steer.steer(state), speed.throttle(state)], dtype=np.float32)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            return k + 1, obs
    return steps, obs


def test_metadata_declares_both_modes_at_ten_fps() -> None:
    assert set(DrivingEnv.metadata["render_modes"]) == {"rgb_array", "human"}
    assert DrivingEnv.metadata["render_fps"] == 10
    assert 1.0 / DrivingEnv.metadata["render_fps"] == pytest.approx(DrivingConfig().car.dt)
    with pytest.raises(ValueError, match="render_mode"):
        DrivingEnv("curvy_loop", render_mode="rgb")


def test_rgb_array_draws_car_road_grass_and_route() -> None:
    env = DrivingEnv("curvy_loop", render_mode="rgb_array")
    try:
        env.reset(seed=0, options=STRAIGHT)
        frame = env.render()
        assert frame.shape == (H, W, 3) and frame.dtype == np.uint8
        assert _close(frame[CAR_V, CAR_U], chase_view.EGO)
        assert _close(frame[H - 5, 5], chase_view.GRASS)  # a corner, far off the road
        lane = env.road.half_width * chase_view.PIXELS_PER_METRE
        # Ahead of the car (the route starts straight), halfway to the right edge: asphalt.
        assert _close(frame[CAR_V - 40, CAR_U + round(0.5 * lane)], chase_view.ASPHALT)
        # The route ahead is drawn from the car's centre upwards.
        assert _close(frame[CAR_V - 60, CAR_U], chase_view.ROUTE, tol=60)
        assert env.render_mode == "rgb_array" and DrivingEnv("curvy_loop").render() is None
    finally:
        env.close()


def test_background_vehicle_appears_where_it_is() -> None:
    env = DrivingEnv("curvy_loop", render_mode="rgb_array")
    try:
        env.reset(seed=0, options=STRAIGHT)
        st = env.privileged_state()
        ahead = 10.0  # [m]
        x, y = st.x + ahead * math.cos(st.heading), st.y + ahead * math.sin(st.heading)
        env._vehicles = np.array([[x, y, st.heading, 0.0]])  # no SUMO on this road
        frame = env.render()
        v = CAR_V - round(ahead * chase_view.PIXELS_PER_METRE)
        assert _close(frame[v, CAR_U], chase_view.TRAFFIC)
        env._vehicles = np.zeros((0, 4))
        assert not _close(env.render()[v, CAR_U], chase_view.TRAFFIC)
    finally:
        env.close()


def test_camera_inset_is_the_policy_frame_pixel_for_pixel() -> None:
    truth = DrivingEnv("hairpin", DrivingConfig(obs="truth"), render_mode="rgb_array")
    camera = DrivingEnv("hairpin", DrivingConfig(obs="camera"), render_mode="rgb_array")
    try:
        truth.reset(seed=3)
        camera.reset(seed=3)
        _, obs = _drive(camera, 5)
        _drive(truth, 5)
        with_inset, without = camera.render(), truth.render()
        k, m = chase_view.INSET_SCALE, chase_view.INSET_MARGIN
        top, left = m + 24, W - k * obs.shape[1] - m
        inset = with_inset[top : top + k * obs.shape[0], left : left + k * obs.shape[1]]
        np.testing.assert_array_equal(inset, np.repeat(np.repeat(obs, k, axis=0), k, axis=1))
        assert not np.array_equal(without[top : top + 20, left : left + 20], inset[:20, :20])
    finally:
        truth.close()
        camera.close()


def test_human_mode_runs_headless(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    import pygame

    env = DrivingEnv("curvy_loop", render_mode="human")
    try:
        env.reset(seed=0)
        assert env.render() is None
        env.step(np.array([0.0, 0.0], dtype=np.float32))
        surface = pygame.display.get_surface()
        assert surface is not None and surface.get_size() == (W, H)
        pixels = pygame.surfarray.array3d(surface).swapaxes(0, 1)
        assert _close(pixels[CAR_V, CAR_U], chase_view.EGO)
    finally:
        env.close()
    assert not pygame.display.get_init()


def test_record_video_writes_a_readable_episode(tmp_path: Path) -> None:
    steps_max = 25
    env = gym.make(
        DRIVING_ENV_IDS["curvy_loop"],
        render_mode="rgb_array",
        config=DrivingConfig(obs="camera", max_steps=steps_max),
    )
    folder = tmp_path / "videos"  # RecordVideo warns about a folder that exists
    env = gym.wrappers.RecordVideo(env, str(folder), episode_trigger=lambda e: e == 0)
    env.reset(seed=1)
    steps, _ = _drive(env, steps_max + 5)
    env.close()
    videos = sorted(folder.glob("*.mp4"))
    assert len(videos) == 1
    capture = cv2.VideoCapture(str(videos[0]))
    frames = []
    while True:
        ok, frame = capture.read()
        if not ok:
            break
        frames.append(frame)
    fps = capture.get(cv2.CAP_PROP_FPS)
    capture.release()
    assert steps == steps_max
    assert len(frames) == steps + 1  # the reset's frame and one per step
    assert frames[0].shape == (H, W, 3)
    assert fps == pytest.approx(10.0)
    for frame in (frames[0], frames[-1]):
        assert frame.std() > 20.0  # not blank: grass, road, car, inset
        rgb = frame[CAR_V, CAR_U, ::-1]
        assert _close(rgb, chase_view.EGO, tol=40)
    assert not np.array_equal(frames[0], frames[-1])  # the car moved: the road did too
