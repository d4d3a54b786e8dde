"""Envs of one road share one pybullet scene and see the same pixels as from their own."""

from __future__ import annotations

import numpy as np
import pytest

from hfbench.scenarios.envs.driving_env import DrivingConfig, DrivingEnv
from hfbench.scenarios.render.camera import CameraConfig, RoadRenderer
from hfbench.scenarios.render.shared_camera import SharedCamera, camera_for, shared_scenes
from hfbench.scenarios.road.centre_line import Road

STRAIGHT = Road(np.array([[0.0, 0.0], [400.0, 0.0]]), lane_width=3.5, closed=False)
# Poses (x [m], y [m], heading [rad]) far enough apart that different road chunks show.
POSES = [(20.0, 0.2, 0.0), (300.0, -0.5, 0.1), (150.0, 1.0, -0.2), (20.0, 0.2, 0.0)]


def test_leases_of_one_road_interleaved_render_what_private_scenes_render() -> None:
    before = shared_scenes()
    a, b = SharedCamera(STRAIGHT, CameraConfig()), SharedCamera(STRAIGHT, CameraConfig())
    own_a, own_b = RoadRenderer(STRAIGHT), RoadRenderer(STRAIGHT)
    try:
        assert shared_scenes() == before + 1
        for pose_a, pose_b in zip(POSES, reversed(POSES), strict=True):
            np.testing.assert_array_equal(a.render(*pose_a), own_a.render(*pose_a))
            np.testing.assert_array_equal(b.render(*pose_b), own_b.render(*pose_b))
    finally:
        for camera in (a, b, own_a, own_b):
            camera.close()
    assert shared_scenes() == before


def test_the_scene_lives_until_its_last_lease_closes() -> None:
    before = shared_scenes()
    a, b = SharedCamera(STRAIGHT, CameraConfig()), SharedCamera(STRAIGHT, CameraConfig())
    a.close()
    a.close()  # idempotent: must not take b's lease
    assert shared_scenes() == before + 1
    assert b.render(*POSES[0]).shape == (64, 64, 3)
    b.close()
    assert shared_scenes() == before
    with pytest.raises(RuntimeError, match="closed"):
        b.render(*POSES[0])


def test_other_roads_and_cameras_get_scenes_of_their_own() -> None:
    bent = Road(np.array([[0.0, 0.0], [200.0, 0.0], [300.0, 80.0]]), 3.5, closed=False)
    before = shared_scenes()
    cameras = [
        SharedCamera(STRAIGHT, CameraConfig()),
        SharedCamera(bent, CameraConfig()),
        SharedCamera(STRAIGHT, CameraConfig(fov=60.0)),
    ]
    try:
        assert shared_scenes() == before + 3
    finally:
        for camera in cameras:
            camera.close()


def test_traffic_gets_a_scene_of_its_own_and_a_shared_scene_refuses_vehicles() -> None:
    own = camera_for(STRAIGHT, CameraConfig(), vehicles_max=2)
    shared = camera_for(STRAIGHT, CameraConfig(), vehicles_max=0)
    try:
        assert isinstance(own, RoadRenderer) and isinstance(shared, SharedCamera)
        with pytest.raises(ValueError, match="no traffic"):
            shared.render(20.0, 0.0, 0.0, np.array([[30.0, 0.0, 0.0]]))
    finally:
        own.close()
        shared.close()


def test_latent_envs_of_one_scenario_share_a_scene_and_traffic_envs_do_not() -> None:
    before = shared_scenes()
    loops = [DrivingEnv("curvy_loop", DrivingConfig(obs="latent")) for _ in range(3)]
    traffic = DrivingEnv("highway_traffic", DrivingConfig(obs="latent"))
    try:
        assert shared_scenes() == before + 1
        assert isinstance(traffic._obs_model.renderer, RoadRenderer)
        first = [env.reset(seed=7)[0] for env in loops]
        for obs in first[1:]:
            np.testing.assert_array_equal(obs, first[0])
    finally:
        for env in (*loops, traffic):
            env.close()
    assert shared_scenes() == before
