"""The reward pays only for driving the route: holding full lock earns less than a lap.

Under the v0 reward (the speed alone) full left lock at half throttle on the three-lane
``highway_traffic`` loop without traffic circled in place and earned 7,662 in 2,000 steps
against 1,953 for the expert's lap.
"""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import hfbench  # noqa: F401 - registers the ids
from hfbench.oracles.experts.driving_expert import make_driving_expert
from hfbench.scenarios.envs.driving_env import OFF_ROAD_PENALTY, DrivingConfig, DrivingEnv
from hfbench.scenarios.envs.driving_spec import catalogue_names, spec_from_net
from hfbench.scenarios.sumo.network import sumo_binary

HORIZON = 2000  # [steps] of a fixed-action episode at most


def _options(env: DrivingEnv, lateral: float = 0.0) -> dict[str, float]:
    opts = {"lateral": lateral, "heading_offset": 0.0}
    return opts if env.road.closed else {**opts, "s": 0.0}


def oracle_lap(env: DrivingEnv) -> float:
    expert = make_driving_expert("steer", "continuous", "lqr")
    env.reset(seed=0, options=_options(env))
    expert.reset(np.random.default_rng(0))
    total = 0.0
    while True:
        _, reward, terminated, truncated, info = env.step(expert.act(env))
        total += reward
        if terminated or truncated:
            assert info["lap_completed"], "the oracle must complete its lap"
            return total


def fixed_action_return(env: DrivingEnv, action, lateral: float) -> float:
    env.reset(seed=0, options=_options(env, lateral))
    total = 0.0
    for _ in range(HORIZON):
        _, reward, terminated, truncated, _ = env.step(action)
        total += reward
        if terminated or truncated:
            break
    return total


def assert_full_lock_earns_less(env: DrivingEnv) -> None:
    lap = oracle_lap(env)
    road = env.road
    # Lane centre, and the middle of the drivable width (room to circle on wide roads).
    laterals = sorted({0.0, 0.5 * (road.left_width - road.right_width)})
    for steer in (-1.0, 1.0):
        for throttle in (0.0, 0.5, 1.0):
            for lateral in laterals:
                got = fixed_action_return(env, np.array([steer, throttle]), lateral)
                assert got < lap, (steer, throttle, lateral, got, lap)


@pytest.mark.parametrize("name", catalogue_names())
def test_full_lock_earns_less_than_the_oracle_lap(name: str) -> None:
    assert_full_lock_earns_less(DrivingEnv(name, DrivingConfig(obs="truth", traffic=False)))


def test_full_lock_on_a_wide_user_network(tmp_path: Path) -> None:
    net = tmp_path / "wide.net.xml"
    subprocess.run(
        [
            str(sumo_binary("netgenerate")),
            "--grid",
            "--grid.number",
            "3",
            "--grid.length",
            "120",
            "-L",
            "3",
            "--output-file",
            str(net),
        ],
        check=True,
        capture_output=True,
    )
    env = DrivingEnv(spec_from_net(net), DrivingConfig(obs="truth"))
    assert env.road.left_width > 7.0  # three lanes to circle on
    assert_full_lock_earns_less(env)


def test_highway_left_lock_at_half_throttle_no_longer_pays() -> None:
    assert "hfbench/HighwayTraffic-v2" in gym.registry
    inner = DrivingEnv("highway_traffic", DrivingConfig(obs="truth", traffic=False))
    lap = oracle_lap(inner)
    assert lap == pytest.approx(1953, rel=0.05)
    got = fixed_action_return(inner, np.array([1.0, 0.5]), 0.0)
    assert got < 0.0 < lap


def test_reward_along_the_lane_is_the_papers() -> None:
    """Driving along the lane, the reward is speed / (max accel - min accel) (eq. 11)."""
    env = DrivingEnv("curvy_loop", DrivingConfig(obs="truth"))
    env.reset(seed=0, options={"lateral": 0.0, "heading_offset": 0.0, "s": 0.0})
    _, reward, *_ = env.step([0.0, 0.0])  # starts on a straight, aligned
    state = env.privileged_state()
    assert abs(state.heading_error) < 1e-3
    paper = state.speed / env.car.accel_range
    assert reward == pytest.approx(paper * math.cos(state.heading_error), rel=1e-12)
    assert reward == pytest.approx(paper, rel=1e-6)


def test_an_oracle_lap_earns_as_under_the_papers_reward() -> None:
    env = DrivingEnv("hairpin", DrivingConfig(obs="truth"))
    expert = make_driving_expert("steer", "continuous", "lqr")
    env.reset(seed=1, options={"s": 0.0})
    expert.reset(np.random.default_rng(1))
    ours = paper = 0.0
    while True:
        _, reward, terminated, truncated, _ = env.step(expert.act(env))
        ours += reward
        paper += env.privileged_state().speed / env.car.accel_range
        if terminated or truncated:
            break
    assert ours == pytest.approx(paper, rel=2e-3)


def test_wrong_way_ends_the_episode() -> None:
    env = DrivingEnv("curvy_loop", DrivingConfig(obs="truth"))
    env.reset(seed=0, options={"lateral": 0.0, "heading_offset": 0.6 * math.pi})
    _, reward, terminated, _, info = env.step([0.0, 0.0])
    assert terminated and info["wrong_way"] and reward == OFF_ROAD_PENALTY


def test_standing_still_ends_the_episode() -> None:
    env = DrivingEnv("curvy_loop", DrivingConfig(obs="truth", throttle_offset=0.0))
    env.reset(seed=0, options={"lateral": 0.0, "speed": 0.0})
    total, steps = 0.0, 0
    while True:
        _, reward, terminated, truncated, info = env.step([0.0, 0.0])
        total, steps = total + reward, steps + 1
        if terminated or truncated:
            break
    assert terminated and info["stalled"] and steps == 50  # STALL_TIME = 5 s
    assert total == OFF_ROAD_PENALTY
