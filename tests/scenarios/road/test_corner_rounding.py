"""Corner rounding: kinked junction turns become drivable; gentle lines stay as they are."""

from __future__ import annotations

import numpy as np
import pytest

from hfbench.scenarios.road.centre_line import Road
from hfbench.scenarios.road.corner_rounding import MIN_TURN_RADIUS, limit_curvature


def _kink(n: int = 41) -> np.ndarray:
    """50 m east, then 50 m north: a 90° corner with no radius at all."""
    east = np.stack([np.linspace(-50.0, 0.0, n), np.zeros(n)], axis=-1)
    north = np.stack([np.zeros(n), np.linspace(0.0, 50.0, n)], axis=-1)[1:]
    return np.vstack([east, north])


def test_a_sharp_corner_is_rounded_to_the_minimum_radius() -> None:
    raw = Road(_kink(), 3.2, closed=False)
    assert np.abs(raw._curv_grid).max() > 0.5  # a kink: far tighter than the car turns
    road = Road(limit_curvature(_kink(), closed=False), 3.2, closed=False)
    assert np.abs(road._curv_grid).max() <= 1.0 / MIN_TURN_RADIUS + 0.01
    # Far from the corner the line has not moved; at the corner it is cut by a few metres.
    _, lat, *_ = road.project(np.array([-45.0, 0.0]), np.array([0.0, 45.0]))
    assert np.abs(lat).max() < 1e-6
    _, lat_corner, *_ = road.project(0.0, 0.0)
    assert 0.5 < abs(lat_corner) < 3.5  # 3.1 m for this kink of no radius
    assert road.heading_at(road.length) == pytest.approx(np.pi / 2, abs=1e-6)


def test_a_loop_of_kinks_stays_closed() -> None:
    square = np.array([[0.0, 0.0], [60.0, 0.0], [60.0, 60.0], [0.0, 60.0]])
    dense = np.vstack(
        [
            np.linspace(a, b, 30, endpoint=False)
            for a, b in zip(square, np.roll(square, -1, axis=0), strict=True)
        ]
    )
    road = Road(limit_curvature(dense, closed=True), 3.2, closed=True)
    assert np.abs(road._curv_grid).max() <= 1.0 / MIN_TURN_RADIUS + 0.01
    turn = road._theta[-1] - road._theta[0]
    assert turn == pytest.approx(2 * np.pi, abs=1e-6)


def test_a_gentle_line_is_returned_unchanged() -> None:
    t = np.linspace(0.0, np.pi, 200)
    arc = 20.0 * np.stack([np.cos(t), np.sin(t)], axis=-1)  # radius 20 m
    assert limit_curvature(arc, closed=False) is arc
