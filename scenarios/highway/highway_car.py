"""highway-env's ego vehicle behind the suite's ``Car`` protocol (``scenarios.vehicle.cars``).

``HighwayCar`` is what ``DrivingEnv`` steps, places and reads as its car, so that the
adapter inherits the env's step, reward, ends, info and privileged state unchanged:

* ``step(steer, throttle)`` takes the suite's command (throttle with the offset added,
  in [0, 1]). The steer sets highway-env's front-wheel angle, ``steer · max_steer``
  (its steering range, ±π/4); the throttle commands a target speed
  ``throttle · max_speed`` tracked as by the suite's kinematic bicycle (``speed_gain``,
  acceleration clipped to the acceleration range), and that acceleration goes to
  highway-env, whose one step (dt = 0.1 s) moves its whole world: the ego car and its
  traffic;
* ``place`` moves highway-env's vehicle to a pose;
* ``x``, ``y``, ``heading``, ``speed`` and ``steer`` are read back from highway-env after
  each; ``sideslip`` is its ``BicycleVehicle``'s (0 on its kinematic ``Vehicle``) and
  ``lateral_accel`` the kinematic bicycle's ``v² sin β / (L / 2)``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hfbench.scenarios.common.scalar import clamp
from hfbench.scenarios.vehicle.cars import CarParams
from hfbench.scenarios.vehicle.kinematic_bicycle import BicycleParams


def highway_car_params(config: dict[str, Any]) -> BicycleParams:
    """The suite's description of highway-env's ego vehicle under ``config``: its length as
    wheelbase (the kinematic ``Vehicle``'s yaw rate is ``v sin β / (LENGTH / 2)``), its
    steering and acceleration ranges and its policy period."""
    from highway_env.vehicle.kinematics import Vehicle

    accel = config["action"]["acceleration_range"]
    steer = config["action"]["steering_range"]
    return BicycleParams(
        wheelbase=Vehicle.LENGTH,
        max_steer=float(steer[1]),
        min_accel=float(accel[0]),
        max_accel=float(accel[1]),
        length=Vehicle.LENGTH,
        width=Vehicle.WIDTH,
        dt=1.0 / config["policy_frequency"],
    )


class HighwayCar:
    """The ego vehicle of a highway-env env, moved by highway-env's own step.

    Args:
        highway: The highway-env env (its ``vehicle`` is the ego car after each reset).
        params: Its constants (``highway_car_params``).
    """

    def __init__(self, highway: Any, params: BicycleParams) -> None:
        self.params: CarParams = params
        self._p = params
        self._highway = highway
        self.highway_reward = 0.0
        """highway-env's own reward of the last step (0 after ``place``)."""
        self._publish()

    def place(self, x: float, y: float, heading: float, speed: float) -> None:
        """Put highway-env's ego vehicle at a pose, at ``speed`` [m/s]."""
        vehicle = self._highway.vehicle
        vehicle.position = np.array([x, y])
        vehicle.heading = heading
        vehicle.speed = speed
        vehicle.on_state_update()
        self.highway_reward = 0.0
        self._publish()

    def step(self, steer_cmd: float, throttle: float) -> None:
        """One highway-env step: front-wheel angle from ``steer_cmd`` in [-1, 1], the
        acceleration that tracks the target speed of ``throttle`` in [0, 1]."""
        p = self._p
        accel = clamp(
            p.speed_gain * (throttle * p.max_speed - self.speed), p.min_accel, p.max_accel
        )
        accel_cmd = 2.0 * (accel - p.min_accel) / p.accel_range - 1.0
        _, reward, *_ = self._highway.step(np.array([accel_cmd, steer_cmd], dtype=np.float32))
        self.highway_reward = float(reward)
        self._publish()

    def _publish(self) -> None:
        vehicle = self._highway.vehicle
        self.x, self.y = (float(v) for v in vehicle.position)
        self.heading = float(vehicle.heading)
        self.speed = float(vehicle.speed)
        self.steer = float(vehicle.action.get("steering", 0.0)) if vehicle.action else 0.0
        lateral_speed = float(getattr(vehicle, "lateral_speed", 0.0))  # BicycleVehicle's
        self.sideslip = math.atan2(lateral_speed, max(self.speed, 1e-6)) if lateral_speed else 0.0
        beta = math.atan(0.5 * math.tan(self.steer))
        self.lateral_accel = self.speed**2 * math.sin(beta) / (0.5 * self._p.wheelbase)
