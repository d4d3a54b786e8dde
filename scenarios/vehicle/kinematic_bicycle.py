"""Kinematic bicycle model of the ego car, referenced at its centre of gravity.

Lateral motion follows the kinematic bicycle with the slip angle
``β = atan(l_r / L · tan δ)`` and ``l_r = L / 2`` (as HighwayEnv's ``Vehicle``): the
pose (x, y) is the car's centre, which is also what the on-road test checks.

Longitudinal motion: the throttle in [0, 1] commands a target speed
``throttle · max_speed``, tracked with gain ``speed_gain`` and the acceleration clipped
to [min_accel, max_accel]. With the defaults, throttle 0.2 — the paper's offset alone,
policy throttle 0 — cruises at 10 m/s, and the reward ``speed / (max_accel - min_accel)``
is 10 / 9 ≈ 1.1 per step there (paper, eq. 11).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hfbench.scenarios.common.scalar import clamp, wrap_angle

DT = 0.1  # [s] control period of the driving environments


@dataclass(frozen=True)
class BicycleParams:
    """Constants of the ego car.

    Attributes:
        wheelbase: Distance between the axles L [m].
        max_steer: Road-wheel angle at steer command ±1 [rad].
        max_accel: Largest acceleration [m/s²].
        min_accel: Largest braking, negative [m/s²].
        max_speed: Speed at throttle 1 [m/s].
        speed_gain: Gain of the speed tracking [1/s].
        max_steer_rate: Fastest change of the road-wheel angle [rad/s] (a steering actuator,
            as in a real car or CARLA's vehicles); ``inf`` makes steering instantaneous.
        length: Body length [m] (collision box, SUMO vehicle).
        width: Body width [m].
        dt: Integration step [s].
    """

    wheelbase: float = 2.7
    max_steer: float = 0.6
    max_accel: float = 3.0
    min_accel: float = -6.0
    max_speed: float = 50.0
    speed_gain: float = 1.0
    max_steer_rate: float = math.inf
    length: float = 4.5
    width: float = 1.8
    dt: float = DT

    @property
    def accel_range(self) -> float:
        """``max_accel - min_accel`` [m/s²], the reward's denominator (paper, eq. 11)."""
        return self.max_accel - self.min_accel


def step(
    p: BicycleParams,
    x: float,
    y: float,
    heading: float,
    speed: float,
    steer_cmd: float,
    throttle: float,
    steer: float | None = None,
) -> tuple[float, float, float, float, float]:
    """Advance the car by one step ``p.dt`` (explicit Euler, plain floats for speed).

    Args:
        p: Car constants.
        x: Centre x [m].
        y: Centre y [m].
        heading: Heading [rad], counter-clockwise from +x.
        speed: Speed [m/s], ≥ 0.
        steer_cmd: Steering command in [-1, 1], positive to the left (clipped).
        throttle: Executed throttle in [0, 1] (clipped).
        steer: Road-wheel angle before the step [rad]; it moves towards the commanded
            angle at most ``max_steer_rate * dt``. None = reach the command at once.

    Returns:
        ``(x, y, heading, speed, steer)`` after the step; ``steer`` is the road-wheel
        angle [rad] that was applied.
    """
    steer_cmd = clamp(steer_cmd, -1.0, 1.0)
    throttle = clamp(throttle, 0.0, 1.0)
    target = steer_cmd * p.max_steer
    if steer is None:
        steer = target
    else:
        limit = p.max_steer_rate * p.dt
        steer += -limit if target - steer < -limit else min(target - steer, limit)
    beta = math.atan(0.5 * math.tan(steer))
    x += speed * math.cos(heading + beta) * p.dt
    y += speed * math.sin(heading + beta) * p.dt
    heading += speed * math.sin(beta) / (0.5 * p.wheelbase) * p.dt
    heading = wrap_angle(heading)
    accel = p.speed_gain * (throttle * p.max_speed - speed)
    accel = clamp(accel, p.min_accel, p.max_accel)
    speed += accel * p.dt
    speed = clamp(speed, 0.0, p.max_speed)
    return x, y, heading, speed, steer


def steady_throttle(p: BicycleParams, speed: float) -> float:
    """Executed throttle that holds ``speed`` [m/s] constant."""
    return clamp(speed / p.max_speed, 0.0, 1.0)
