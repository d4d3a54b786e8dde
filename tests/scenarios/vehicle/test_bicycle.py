"""Kinematic bicycle physics."""

from __future__ import annotations

import math

import pytest

from hfbench.scenarios.vehicle.kinematic_bicycle import (
    BicycleParams,
    steady_throttle,
    step,
)

P = BicycleParams()


def test_straight_at_constant_speed() -> None:
    x, y, h, v = 0.0, 0.0, 0.0, 10.0
    for _ in range(100):  # 10 s
        x, y, h, v, _ = step(P, x, y, h, v, 0.0, steady_throttle(P, 10.0))
    assert x == pytest.approx(100.0)
    assert y == pytest.approx(0.0)
    assert v == pytest.approx(10.0)


def test_acceleration_is_clipped_and_distance_matches() -> None:
    x, v = 0.0, 0.0
    expected_x, expected_v = 0.0, 0.0
    for _ in range(20):
        x, _, _, v, _ = step(P, x, 0.0, 0.0, v, 0.0, 1.0)
        expected_x += expected_v * P.dt  # explicit Euler: position uses the old speed
        expected_v += P.max_accel * P.dt
    assert v == pytest.approx(expected_v)
    assert x == pytest.approx(expected_x)


def test_braking_and_no_reverse() -> None:
    _, _, _, v, _ = step(P, 0, 0, 0, 10.0, 0.0, 0.0)
    assert v == pytest.approx(10.0 + P.min_accel * P.dt)
    v = 0.5
    for _ in range(200):
        _, _, _, v, _ = step(P, 0, 0, 0, v, 0.0, 0.0)
        assert v >= 0.0
    assert v == pytest.approx(0.0, abs=1e-6)


def test_turn_rate_of_constant_steer() -> None:
    steer = 0.5 * P.max_steer
    beta = math.atan(0.5 * math.tan(steer))
    _, _, h, _, applied = step(P, 0, 0, 0, 8.0, 0.5, steady_throttle(P, 8.0))
    assert applied == pytest.approx(steer)
    assert h == pytest.approx(8.0 * math.sin(beta) / (0.5 * P.wheelbase) * P.dt)


def test_reward_scale_is_paper_value() -> None:
    # Paper eq. 11: speed / (max accel - min accel) ≈ 1.1 per step at cruise speed.
    assert 10.0 / P.accel_range == pytest.approx(1.1, abs=0.02)
    assert steady_throttle(P, 10.0) == pytest.approx(0.2)
