"""The highway-env adapter on the real highway-env: the env contract, the oracles' lap,
highway-env's own Kinematics observation, and frames drawn headless."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from highway_env.envs.common.observation import KinematicObservation

import hfbench  # noqa: F401 - registers the ids
from hfbench.drives.expert_drive import run_drive
from hfbench.protocol.config import RunConfig
from hfbench.scenarios.envs.highway_tracks import HIGHWAY_TRACKS, register_highway_envs
from hfbench.scenarios.envs.registry import get_scenario
from hfbench.scenarios.highway.adapter import HighwayDrivingEnv
from hfbench.scenarios.highway.kinematics_observation import kinematics_rows

NAMES = list(HIGHWAY_TRACKS)


@pytest.mark.parametrize("name", NAMES)
def test_the_wrapped_env_passes_gymnasiums_env_checker(name: str) -> None:
    env = HighwayDrivingEnv(name)
    check_env(env, skip_render_check=True)
    env.close()


def test_the_registered_ids_make_and_step() -> None:
    for env_id in register_highway_envs():
        env = gym.make(env_id)
        obs, _ = env.reset(seed=0)
        assert env.observation_space.contains(obs)
        env.step(env.action_space.sample())
        env.close()


@pytest.mark.parametrize("name", NAMES)
def test_the_suites_lqr_oracle_drives_a_lap_through_highway_envs_lanes(name: str) -> None:
    result = run_drive(name, "lqr", "steer", "continuous", laps=1, seed=0)
    assert result.laps_completed == 1
    assert result.off_road_events == result.collisions == 0
    assert result.mean_abs_lateral < 0.3


def test_the_head_channel_drives_the_racetrack_too() -> None:
    result = run_drive("highway:racetrack", "pure_pursuit", "head", "discrete", laps=1, seed=1)
    assert result.laps_completed == 1


def test_the_privileged_state_is_highway_envs_lane_state() -> None:
    env = HighwayDrivingEnv("highway:racetrack")
    env.reset(seed=3, options={"lateral": 0.7, "heading_offset": 0.05})
    vehicle = env.highway.vehicle
    lane = env.highway.road.network.get_lane(vehicle.lane_index)
    long, lat = lane.local_coordinates(vehicle.position)
    state = env.privileged_state()
    assert state.lateral == pytest.approx(lat, abs=1e-9)
    assert state.lateral == pytest.approx(0.7, abs=1e-6)
    assert state.heading_error == pytest.approx(0.05, abs=1e-6)
    assert state.speed == pytest.approx(HIGHWAY_TRACKS["highway:racetrack"].cruise_speed)
    x, y = state.road.point_at(state.s)
    assert np.hypot(x - lane.position(long, 0)[0], y - lane.position(long, 0)[1]) < 0.05
    env.close()


@pytest.mark.parametrize("name", NAMES)
def test_the_kinematics_mode_equals_highway_envs_own_observation(name: str) -> None:
    env = HighwayDrivingEnv(name)
    env.reset(seed=0)
    config = env.track.kinematics_config()
    own = KinematicObservation(env.highway, **config)
    rng = np.random.default_rng(0)
    for _ in range(30):
        env.step(rng.uniform(-0.3, 0.3, 2).astype(np.float32))
        np.testing.assert_allclose(kinematics_rows(env.highway, config), own.observe(), atol=1e-6)
    env.close()


def test_a_frame_is_not_blank_under_the_dummy_video_driver(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    env = HighwayDrivingEnv("highway:racetrack", render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.zeros(2, dtype=np.float32))
    frame = env.render()
    assert frame is not None and frame.dtype == np.uint8 and frame.shape[2] == 3
    assert frame.max() > 0 and frame.std() > 5.0  # road, markings and cars, not one colour
    env.close()


def test_record_video_writes_highway_frames(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    env = gym.wrappers.RecordVideo(
        gym.make("hfbench/HighwayLaneKeeping-v0", render_mode="rgb_array"), str(tmp_path)
    )
    env.reset(seed=0)
    for _ in range(5):
        env.step(np.zeros(2, dtype=np.float32))
    env.close()
    assert list(tmp_path.glob("*.mp4"))


def test_run_configs_record_highway_envs_config_and_car() -> None:
    config = RunConfig(scenario="highway:racetrack", condition="sac", seed=0, steps=10)
    assert config.vehicle == "highway-kinematic"  # highway-env's own car, not the suite's
    assert "racetrack-v1" in config.highway_env and "policy_frequency" in config.highway_env
    other = RunConfig(scenario="highway:lane-keeping", condition="sac", seed=0, steps=10)
    assert other.run_id() != config.run_id()
    assert RunConfig.from_dict(config.to_dict()) == config
    assert get_scenario("highway:racetrack").kind == "driving"
