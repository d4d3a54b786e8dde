"""The friction-limited car: CommonRoad's single track in the linear range, a grip limit
beyond it, and a car that leaves the road when it enters a tight curve too fast."""

from __future__ import annotations

import math

import numpy as np
import pytest
from vehiclemodels.parameters_vehicle2 import parameters_vehicle2
from vehiclemodels.vehicle_dynamics_st import vehicle_dynamics_st

from hfbench.oracles.controllers.pure_pursuit import PurePursuit
from hfbench.oracles.controllers.speed_keeper import SpeedKeeper
from hfbench.scenarios.envs.driving_env import DrivingConfig, DrivingEnv
from hfbench.scenarios.vehicle import kinematic_bicycle
from hfbench.scenarios.vehicle.kinematic_bicycle import BicycleParams
from hfbench.scenarios.vehicle.single_track import (
    GRAVITY,
    SingleTrackParams,
    SingleTrackState,
    steady_throttle,
    step,
)

P = SingleTrackParams()
# Every tyre force lies inside its friction circle: the bound is exact up to rounding.
LATERAL_TOLERANCE = 1e-9


def test_parameters_are_commonroad_vehicle_2() -> None:
    cr = parameters_vehicle2()
    assert P.mass == pytest.approx(cr.m, rel=1e-4)
    assert P.yaw_inertia == pytest.approx(cr.I_z, rel=1e-4)
    assert P.cg_to_front == pytest.approx(cr.a, rel=1e-3)
    assert P.cg_to_rear == pytest.approx(cr.b, rel=1e-3)
    assert P.cg_height == pytest.approx(cr.h_s, rel=1e-3)
    assert P.tyre_stiffness == pytest.approx(-cr.tire.p_ky1, rel=1e-4)
    assert P.tyre_shape == pytest.approx(cr.tire.p_cy1, rel=1e-4)
    assert P.length == pytest.approx(cr.l, rel=1e-3)
    assert P.width == pytest.approx(cr.w, rel=1e-3)


def _commonroad_drive(delta: float, speed: float, seconds: float) -> np.ndarray:
    """CommonRoad's ST model at a constant wheel angle and speed, Euler at 1 ms."""
    cr = parameters_vehicle2()
    x = [0.0, 0.0, delta, speed, 0.0, 0.0, 0.0]
    h = 0.001
    for _ in range(round(seconds / h)):
        f = vehicle_dynamics_st(x, [0.0, 0.0], cr)
        x = [xi + h * fi for xi, fi in zip(x, f, strict=True)]
    return np.array(x)


@pytest.mark.parametrize("delta", [0.01, -0.02, 0.04])
def test_the_linear_range_is_commonroads_single_track(delta: float) -> None:
    speed, seconds = 10.0, 3.0
    reference = _commonroad_drive(delta, speed, seconds)
    s = SingleTrackState(vx=speed, steer=delta)
    for _ in range(round(seconds / P.dt)):
        s = step(P, s, delta / P.max_steer, steady_throttle(P, speed), 1.0)
    # Same equations below the tyres' peak; the 10 ms Euler step against 1 ms leaves cm.
    assert s.x == pytest.approx(reference[0], abs=0.05)
    assert s.y == pytest.approx(reference[1], abs=0.05)
    assert s.heading == pytest.approx(reference[4], abs=2e-3)
    assert s.yaw_rate == pytest.approx(reference[5], abs=2e-3)


def test_a_gentle_curve_at_cruise_speed_is_the_kinematic_bicycles() -> None:
    kinematic = BicycleParams(wheelbase=P.wheelbase)
    speed, command = 10.0, 0.05
    s = SingleTrackState(vx=speed)
    x, y, h, v = 0.0, 0.0, 0.0, speed
    for _ in range(50):
        s = step(P, s, command, steady_throttle(P, speed), 1.0)
        x, y, h, v, _ = kinematic_bicycle.step(
            kinematic, x, y, h, v, command, kinematic_bicycle.steady_throttle(kinematic, speed)
        )
    # Path curvature in steady state: the load-proportional tyres make the car neutral.
    assert s.yaw_rate / s.speed == pytest.approx(
        math.tan(command * P.max_steer) / P.wheelbase, rel=0.02
    )
    assert math.hypot(s.x - x, s.y - y) < 0.5  # after 50 m


def test_full_lock_at_30_mps_cannot_follow_a_25_m_radius() -> None:
    # A 25 m circle tangent to the x axis at the origin, centre (0, 25): full lock left.
    s = SingleTrackState(vx=30.0)
    left = False
    peak = 0.0
    for _ in range(20):  # 2 s
        s = step(P, s, 1.0, steady_throttle(P, 30.0), 1.0)
        peak = max(peak, abs(s.lateral_accel))
        left = left or abs(math.hypot(s.x, s.y - 25.0) - 25.0) > 1.75  # half a lane
    assert left
    assert peak <= GRAVITY * (1.0 + LATERAL_TOLERANCE)


@pytest.mark.parametrize("friction", [1.0, 0.6])
def test_random_actions_never_exceed_the_grip(friction: float) -> None:
    rng = np.random.default_rng(7)
    for _ in range(20):
        s = SingleTrackState(vx=float(rng.uniform(0.0, 40.0)))
        for _ in range(60):
            s = step(P, s, float(rng.uniform(-1, 1)), float(rng.uniform(0, 1)), friction)
            assert math.isfinite(s.x) and math.isfinite(s.yaw_rate)
            assert abs(s.lateral_accel) <= friction * GRAVITY * (1.0 + LATERAL_TOLERANCE)
            total = math.hypot(s.lateral_accel, s.longitudinal_accel)
            assert total <= friction * GRAVITY * (1.0 + LATERAL_TOLERANCE)


def test_straight_ahead_is_stable_at_every_speed_and_from_rest() -> None:
    for speed in (0.0, 1.0, 2.5, 10.0, 30.0, 50.0):
        s = SingleTrackState(vx=speed)
        for _ in range(100):
            s = step(P, s, 0.0, steady_throttle(P, max(speed, 5.0)), 1.0)
        assert s.y == pytest.approx(0.0, abs=1e-9)
        assert s.heading == pytest.approx(0.0, abs=1e-9)
        assert s.speed == pytest.approx(max(speed, 5.0), rel=0.02)


def _sharpest_curve(env: DrivingEnv) -> float:
    """Arc length [m] of the road's largest |curvature|."""
    s = np.linspace(0.0, env.road.length, 4000, endpoint=False)
    return float(s[np.argmax(np.abs(env.road.curvature_at(s)))])


def _enter_curve_at(vehicle: str, speed: float) -> tuple[bool, dict]:
    """Spawn 30 m before curvy_loop's sharpest curve (radius 25 m) at ``speed`` and hold
    it through the curve with pure pursuit steering: did the episode end off the road?"""
    env = DrivingEnv("curvy_loop", DrivingConfig(vehicle=vehicle))
    apex = _sharpest_curve(env)
    assert 1.0 / abs(env.road.curvature_fast(apex)) == pytest.approx(25.0, rel=0.1)
    env.reset(
        seed=0, options={"s": apex - 30.0, "lateral": 0.0, "heading_offset": 0.0, "speed": speed}
    )
    steer = PurePursuit()
    info: dict = {}
    hold = speed / env.car.max_speed - env.config.throttle_offset
    for _ in range(60):
        action = np.array([steer.steer(env.privileged_state()), hold], dtype=np.float32)
        _, reward, terminated, _, info = env.step(action)
        if terminated:
            return reward == -100.0 and not info["on_road"], info
    return False, info


def test_the_car_leaves_the_road_entering_a_25_m_curve_at_30_mps() -> None:
    off, _ = _enter_curve_at("dynamic", 30.0)
    assert off
    off, _ = _enter_curve_at("dynamic", 10.0)
    assert not off
    off, _ = _enter_curve_at("kinematic", 30.0)  # no grip limit: the old car makes it
    assert not off


@pytest.mark.parametrize("friction", [1.0, 0.6])
def test_the_expert_drives_a_lap_within_the_grip(friction: float) -> None:
    env = DrivingEnv("curvy_loop", DrivingConfig(friction=friction))
    env.reset(seed=2)
    steer, keeper = PurePursuit(), SpeedKeeper()
    peak = 0.0
    for _ in range(3000):
        state = env.privileged_state()
        action = np.array([steer.steer(state), keeper.throttle(state)], dtype=np.float32)
        _, _, terminated, truncated, info = env.step(action)
        peak = max(peak, abs(info["lateral_accel"]))
        if terminated or truncated:
            break
    assert info["lap_completed"]
    assert peak <= keeper.config.comfort_share * friction * GRAVITY * 1.5
