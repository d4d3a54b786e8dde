"""Pure pursuit on the road's centre line: steer along the arc through a look-ahead point.

The look-ahead distance grows with speed, ``L = gain * v + min_lookahead`` (Coulter 1992;
the same rule as Autoware's and CARLA's pure pursuit). The look-ahead point is the
centre-line point ``L`` metres of arc length ahead of the car's projection; on an open
road past its end the last segment is extended in a straight line, so the point never
runs towards the car near the end.

The ego is a kinematic bicycle referenced at its centre of gravity (``scenarios/bicycle``):
the centre moves along ``heading + β`` with ``β = atan(tan δ / 2)`` and the path
curvature is ``κ = 2 sin β / L_wb``. Pure pursuit's arc is therefore taken tangent to
the *velocity* direction of the centre (heading plus the slip of the wheel angle applied
in the last step), and its curvature ``κ = 2 sin α / d`` (α: angle from the velocity to
the point, d: distance to it) is turned into the wheel angle ``δ = atan(2 tan β)`` with
``β = asin(κ L_wb / 2)``. On a circle of radius R this gives exactly the steady-state
wheel angle of radius R, for any look-ahead (``tests/oracles/controllers/test_oracles.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hfbench.scenarios.common.scalar import clamp
from hfbench.scenarios.envs.driving_env import DrivingState
from hfbench.scenarios.road.centre_line import Road

# Tuned on the catalogue (tests/oracles/controllers/test_oracles.py): 6 m at the 10 m/s cruise
# speed keeps the
# corner cutting in the 15 m hairpins and the urban junctions small, and stays stable behind
# the wheel's 0.2 s reaction delay.
DEFAULT_GAIN = 0.3  # [s] look-ahead per unit speed
DEFAULT_MIN_LOOKAHEAD = 3.0  # [m] look-ahead at standstill


@dataclass(frozen=True)
class PurePursuitConfig:
    """Look-ahead rule ``L = gain * speed + min_lookahead`` of pure pursuit.

    Attributes:
        gain: Look-ahead time k [s], ≥ 0: longer is smoother but cuts corners more.
        min_lookahead: Look-ahead distance at standstill d0 [m], > 0.
    """

    gain: float = DEFAULT_GAIN
    min_lookahead: float = DEFAULT_MIN_LOOKAHEAD

    def __post_init__(self) -> None:
        if self.gain < 0.0:
            raise ValueError(f"gain must be >= 0, got {self.gain}")
        if self.min_lookahead <= 0.0:
            raise ValueError(f"min_lookahead must be > 0, got {self.min_lookahead}")

    def lookahead(self, speed: float) -> float:
        """Look-ahead distance [m] at ``speed`` [m/s]."""
        return self.gain * max(speed, 0.0) + self.min_lookahead


def centre_point_ahead(road: Road, s: float, distance: float) -> tuple[float, float]:
    """Centre-line point ``distance`` [m] of arc length after ``s`` [m].

    Closed roads wrap; open roads are extended straight beyond their end.

    Returns:
        ``(x, y)`` [m].
    """
    target = s + distance
    if road.closed or target <= road.length:
        px, py = road.point_at(target)
        return float(px), float(py)
    ex, ey = road.point_at(road.length)
    h = road.heading_at(road.length)
    beyond = target - road.length
    return float(ex) + beyond * math.cos(h), float(ey) + beyond * math.sin(h)


def slip_angle(wheel_angle: float) -> float:
    """Slip β [rad] of the centre of gravity at road-wheel angle ``wheel_angle`` [rad]."""
    return math.atan(0.5 * math.tan(wheel_angle))


def wheel_angle_for_curvature(curvature: float, wheelbase: float) -> float:
    """Road-wheel angle [rad] whose steady-state path of the centre has ``curvature`` [1/m]."""
    sin_beta = clamp(0.5 * curvature * wheelbase, -1.0, 1.0)
    return math.atan(2.0 * math.tan(math.asin(sin_beta)))


class PurePursuit:
    """Pure-pursuit steering oracle on the road's centre line.

    Args:
        config: Look-ahead rule; defaults to ``PurePursuitConfig()``.
    """

    def __init__(self, config: PurePursuitConfig | None = None) -> None:
        self.config = config if config is not None else PurePursuitConfig()

    def lookahead_distance(self, state: DrivingState) -> float:
        """Look-ahead distance [m] at the car's speed."""
        return self.config.lookahead(state.speed)

    def lookahead_point(self, state: DrivingState) -> tuple[float, float]:
        """The centre-line point at the look-ahead distance ahead of the car, ``(x, y)`` [m]."""
        return centre_point_ahead(state.road, state.s, self.lookahead_distance(state))

    def curvature(self, state: DrivingState) -> float:
        """Curvature [1/m] of the arc from the car's centre to the look-ahead point,
        tangent to the centre's velocity (positive left)."""
        px, py = self.lookahead_point(state)
        dx, dy = px - state.x, py - state.y
        distance = math.hypot(dx, dy)
        if distance < 1e-6:
            return 0.0
        course = state.heading + slip_angle(state.steer)
        alpha = math.atan2(dy, dx) - course
        return 2.0 * math.sin(alpha) / distance

    def steer(self, state: DrivingState) -> float:
        """Steering command in [-1, 1]: road-wheel angle / ``max_steer``, clipped."""
        delta = wheel_angle_for_curvature(self.curvature(state), state.wheelbase)
        command = delta / state.max_steer
        return clamp(command, -1.0, 1.0)
