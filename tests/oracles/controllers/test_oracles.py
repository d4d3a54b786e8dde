"""Steering and speed oracles: control theory by hand, then real SUMO roads.

The drive tests use each oracle directly (with the speed keeper), no channel: they check
the ideal controllers behind the simulated human. Closed routes drive one episode of
``laps`` laps; open routes (``s_bends``, ``hairpin``) have no laps in ``DrivingEnv`` (the
episode ends at the road's end), so there each "lap" is a drive to the end: the first
from the random spawn, the others from the start of the road.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

from hfbench.oracles.controllers.lateral_lqr import LateralLQR, LateralLQRConfig, lateral_model
from hfbench.oracles.controllers.pure_pursuit import (
    PurePursuit,
    PurePursuitConfig,
    slip_angle,
    wheel_angle_for_curvature,
)
from hfbench.oracles.controllers.speed_keeper import SpeedKeeper
from hfbench.scenarios.envs.driving_env import DrivingConfig, DrivingEnv, DrivingState
from hfbench.scenarios.envs.driving_spec import catalogue_names, load_spec
from hfbench.scenarios.road.centre_line import Road

WHEELBASE = 2.7  # [m] BicycleParams' default
MAX_STEER = 0.6  # [rad]
DT = 0.1  # [s]


def state_on(road: Road, s: float, lateral: float = 0.0, **kw) -> DrivingState:
    """A privileged state on ``road`` at arc length s [m], heading along the road."""
    px, py = road.point_at(s)
    h = road.heading_at(s)
    values = {
        "x": float(px) - lateral * math.sin(h),
        "y": float(py) + lateral * math.cos(h),
        "heading": h,
        "speed": 10.0,
        "steer": 0.0,
        "s": s,
        "lateral": lateral,
        "heading_error": 0.0,
        "curvature": road.curvature_at(s),
        "vehicles": np.zeros((0, 4)),
        "road": road,
        "dt": DT,
        "wheelbase": WHEELBASE,
        "max_steer": MAX_STEER,
        "throttle_offset": 0.2,
        "cruise_speed": 10.0,
    }
    values.update(kw)
    return DrivingState(**values)


def circle(radius: float, n: int = 20_000) -> Road:
    """A closed counter-clockwise circle of ``radius`` [m] (left curve)."""
    t = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return Road(np.stack([radius * np.cos(t), radius * np.sin(t)], axis=1), 3.5, closed=True)


# ---------------------------------------------------------------------- LQR


@pytest.mark.parametrize("speed", [3.0, 10.0, 25.0])
def test_lqr_gain_equals_direct_riccati_solution(speed: float) -> None:
    cfg = LateralLQRConfig()
    # The ZOH discretisation of x' = [[0, v], [0, 0]] x + [[v/2], [v/L]] u, by hand.
    a = np.array([[1.0, speed * DT], [0.0, 1.0]])
    b = np.array(
        [[0.5 * speed * DT + speed**2 * DT**2 / (2 * WHEELBASE)], [speed * DT / WHEELBASE]]
    )
    a_model, b_model = lateral_model(speed, DT, WHEELBASE)
    np.testing.assert_allclose(a_model, a, atol=1e-12)
    np.testing.assert_allclose(b_model, b, atol=1e-12)
    q = np.diag([cfg.lateral_cost, cfg.heading_cost])
    r = np.array([[cfg.steer_cost]])
    p = solve_discrete_are(a, b, q, r)
    k = np.linalg.inv(r + b.T @ p @ b) @ b.T @ p @ a
    np.testing.assert_allclose(LateralLQR(cfg).gain(speed, DT, WHEELBASE), k, rtol=1e-9)


def test_lqr_gain_is_scheduled_on_rounded_speed() -> None:
    lqr = LateralLQR(LateralLQRConfig(speed_resolution=0.1))
    np.testing.assert_array_equal(lqr.gain(7.33, DT, WHEELBASE), lqr.gain(7.3, DT, WHEELBASE))
    assert not np.allclose(lqr.gain(7.3, DT, WHEELBASE), lqr.gain(20.0, DT, WHEELBASE))


def test_lqr_is_feed_forward_on_the_centre_line_of_a_circle() -> None:
    road = circle(50.0)
    lqr = LateralLQR(LateralLQRConfig(preview_time=0.0))
    kappa = 1.0 / 50.0
    # On the circle in steady state the heading error is minus the slip: no feedback.
    state = state_on(road, 30.0, heading_error=-slip_angle(WHEELBASE * kappa))
    assert lqr.wheel_angle(state) == pytest.approx(WHEELBASE * kappa, rel=1e-3)
    # Left of the line, it steers right (less than the feed-forward), and vice versa.
    assert lqr.wheel_angle(state_on(road, 30.0, lateral=0.5)) < lqr.wheel_angle(state)
    assert lqr.steer(state_on(road, 30.0, lateral=-0.5)) > lqr.steer(state)


# ---------------------------------------------------------------------- pure pursuit


@pytest.mark.parametrize("radius", [15.0, 50.0])
@pytest.mark.parametrize("lookahead", [4.0, 10.0])
def test_pure_pursuit_on_a_circle_matches_the_geometry(radius: float, lookahead: float) -> None:
    road = circle(radius)
    pp = PurePursuit(PurePursuitConfig(gain=0.0, min_lookahead=lookahead))
    state = state_on(road, 20.0)
    # The point L of arc ahead: chord d = 2R sin(L/2R) at angle α = L/2R off the tangent.
    px, py = pp.lookahead_point(state)
    d = math.hypot(px - state.x, py - state.y)
    assert d == pytest.approx(2 * radius * math.sin(lookahead / (2 * radius)), rel=1e-6)
    alpha = lookahead / (2 * radius)
    kappa = 2 * math.sin(alpha) / d  # pure pursuit's arc: exactly 1/R
    assert kappa == pytest.approx(1.0 / radius, rel=1e-6)
    assert pp.curvature(state) == pytest.approx(kappa, rel=1e-4)
    # Wheel angle of the kinematic bicycle (CG reference) on radius R: sin β = L_wb / 2R.
    delta = math.atan(2.0 * math.tan(math.asin(WHEELBASE / (2 * radius))))
    assert pp.steer(state) == pytest.approx(delta / MAX_STEER, rel=1e-4)
    # The same in steady state: heading turned by -β, velocity along the tangent.
    beta = slip_angle(delta)
    turned = state_on(road, 20.0, heading=state.heading - beta, steer=delta)
    assert pp.steer(turned) == pytest.approx(delta / MAX_STEER, rel=1e-4)


def test_pure_pursuit_lookahead_grows_with_speed_and_extends_open_roads() -> None:
    road = Road(np.array([[0.0, 0.0], [100.0, 0.0]]), 3.5, closed=False)
    pp = PurePursuit(PurePursuitConfig(gain=0.5, min_lookahead=2.0))
    assert pp.lookahead_point(state_on(road, 10.0, speed=10.0)) == pytest.approx((17.0, 0.0))
    assert pp.lookahead_point(state_on(road, 98.0, speed=10.0)) == pytest.approx((105.0, 0.0))
    assert pp.steer(state_on(road, 50.0, lateral=1.0)) < 0.0  # left of the line: turn right
    assert wheel_angle_for_curvature(0.0, WHEELBASE) == 0.0


# ---------------------------------------------------------------------- speed keeper


def test_speed_keeper_compensates_the_throttle_offset() -> None:
    keeper = SpeedKeeper()
    road = Road(np.array([[0.0, 0.0], [100.0, 0.0]]), 3.5, closed=False)
    assert keeper.throttle(state_on(road, 0.0)) == pytest.approx(0.0)  # 0.2 offset = 10 m/s
    fast = state_on(road, 0.0, cruise_speed=20.0)
    assert keeper.throttle(fast) + fast.throttle_offset == pytest.approx(20.0 / 50.0)
    env = DrivingEnv(load_spec("curvy_loop"), DrivingConfig(spawn_speed=4.0))
    env.reset(seed=0)
    for _ in range(80):
        env.step(np.array([0.0, keeper.throttle(env.privileged_state())], dtype=np.float32))
    assert env.privileged_state().speed == pytest.approx(10.0, abs=0.05)


# ---------------------------------------------------------------------- real roads


class OracleDriver:
    """A steering oracle plus the speed keeper, as an ``Expert``."""

    def __init__(self, oracle: LateralLQR | PurePursuit) -> None:
        self.oracle = oracle
        self.keeper = SpeedKeeper()

    def reset(self, rng: np.random.Generator) -> None:
        """Noise-free: nothing to reset."""

    def act(self, env) -> np.ndarray:
        state = env.privileged_state()
        return np.array([self.oracle.steer(state), self.keeper.throttle(state)], np.float32)


def drive_spawns(name: str, driver, spawns: int, laps: int) -> tuple[int, float, float]:
    """Drive ``laps`` laps from each of ``spawns`` seeded random spawns.

    Returns:
        ``(failed episodes, mean |lateral| [m], max |lateral| [m])``.
    """
    spec = load_spec(name)
    env = DrivingEnv(spec, DrivingConfig(laps=laps, max_steps=spec.max_steps * laps))
    closed = env.road.closed
    failures, lateral = 0, []
    try:
        for seed in range(spawns):
            passes = 1 if closed else laps
            for k in range(passes):
                env.reset(seed=seed if k == 0 else None, options={"s": 0.0} if k else None)
                driver.reset(np.random.default_rng(seed))
                while True:
                    _, _, terminated, truncated, info = env.step(driver.act(env))
                    lateral.append(abs(env.privileged_state().lateral))
                    if terminated or truncated:
                        break
                if not info["lap_completed"]:
                    failures += 1
                elif closed:
                    assert info["laps"] == laps
    finally:
        env.close()
    return failures, float(np.mean(lateral)), float(np.max(lateral))


ORACLE_CASES = [
    pytest.param(name, oracle, id=f"{name}-{oracle}")
    for name in catalogue_names()
    for oracle in ("lqr", "pure_pursuit")
]


def _oracle(name: str) -> LateralLQR | PurePursuit:
    return LateralLQR() if name == "lqr" else PurePursuit()


@pytest.mark.parametrize(("name", "oracle"), ORACLE_CASES)
def test_oracle_drives_every_scenario(name: str, oracle: str, record_property) -> None:
    """Fast subset of the slow test below: 5 spawns x 1 lap."""
    failures, mean_lat, max_lat = drive_spawns(name, OracleDriver(_oracle(oracle)), 5, 1)
    record_property("mean_abs_lateral", mean_lat)
    print(f"{name} {oracle}: mean |lateral| {mean_lat:.3f} m, max {max_lat:.3f} m")
    assert failures == 0
    assert mean_lat < 0.25


@pytest.mark.slow
@pytest.mark.parametrize(("name", "oracle"), ORACLE_CASES)
def test_oracle_drives_three_laps_from_twenty_spawns(
    name: str, oracle: str, record_property
) -> None:
    failures, mean_lat, max_lat = drive_spawns(name, OracleDriver(_oracle(oracle)), 20, 3)
    record_property("mean_abs_lateral", mean_lat)
    print(f"{name} {oracle}: mean |lateral| {mean_lat:.3f} m, max {max_lat:.3f} m")
    assert failures == 0
    assert mean_lat < 0.25
