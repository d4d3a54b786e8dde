"""The ego car as the env drives it: one interface over the two vehicle models.

``"dynamic"`` (the default) is the friction-limited single track
(``single_track``); ``"kinematic"`` is the kinematic bicycle of the first published
results (``kinematic_bicycle``), kept so that old and new can be compared.
"""

from __future__ import annotations

import math
from typing import Protocol

from hfbench.scenarios.vehicle import kinematic_bicycle, single_track
from hfbench.scenarios.vehicle.kinematic_bicycle import BicycleParams
from hfbench.scenarios.vehicle.single_track import SingleTrackParams, SingleTrackState

VEHICLES = ("dynamic", "kinematic")
MAX_FRICTION = 1.5  # [-] above any road's (racing slicks on dry asphalt reach about 1.5)


class CarParams(Protocol):
    """What the env and the oracles read of either model's constants."""

    @property
    def dt(self) -> float: ...  # [s]
    @property
    def length(self) -> float: ...  # [m]
    @property
    def width(self) -> float: ...  # [m]
    @property
    def wheelbase(self) -> float: ...  # [m]
    @property
    def max_steer(self) -> float: ...  # [rad]
    @property
    def max_speed(self) -> float: ...  # [m/s]
    @property
    def accel_range(self) -> float: ...  # [m/s²]


class Car(Protocol):
    """The ego car: its pose, speed and last accelerations, moved one step at a time."""

    params: CarParams
    x: float  # [m]
    y: float  # [m]
    heading: float  # [rad]
    speed: float  # [m/s]
    steer: float  # road-wheel angle [rad]
    lateral_accel: float  # [m/s²]
    sideslip: float  # angle of the velocity to the body [rad]

    def place(self, x: float, y: float, heading: float, speed: float) -> None:
        """Put the car at a pose, moving straight ahead at ``speed`` [m/s]."""

    def step(self, steer_cmd: float, throttle: float) -> None:
        """Advance one control period with steering in [-1, 1] and throttle in [0, 1]."""


class KinematicCar:
    """The kinematic bicycle (no grip limit).

    Its ``sideslip`` is reported as 0: the env's reward uses the heading error alone for
    this model, as the published kinematic results did.

    Args:
        params: Constants of the kinematic bicycle.
    """

    def __init__(self, params: BicycleParams) -> None:
        self.params: CarParams = params
        self._p = params
        self.place(0.0, 0.0, 0.0, 0.0)

    def place(self, x: float, y: float, heading: float, speed: float) -> None:
        """Put the car at a pose with the wheels straight."""
        self.x, self.y, self.heading, self.speed = x, y, heading, speed
        self.steer = 0.0
        self.lateral_accel = 0.0
        self.sideslip = 0.0

    def step(self, steer_cmd: float, throttle: float) -> None:
        """One ``kinematic_bicycle.step``."""
        p = self._p
        self.x, self.y, self.heading, self.speed, self.steer = kinematic_bicycle.step(
            p, self.x, self.y, self.heading, self.speed, steer_cmd, throttle, self.steer
        )
        beta = math.atan(0.5 * math.tan(self.steer))
        # The centre of gravity turns at v sin β / l_r on the path: a = v² sin β / l_r.
        self.lateral_accel = self.speed**2 * math.sin(beta) / (0.5 * p.wheelbase)


class DynamicCar:
    """The friction-limited single track.

    Args:
        params: Constants of the single-track car.
        friction: Road friction coefficient μ [-], in (0, ``MAX_FRICTION``].
    """

    def __init__(self, params: SingleTrackParams, friction: float) -> None:
        self.params: CarParams = params
        self._p = params
        self.friction = friction
        self._state = SingleTrackState()
        self.place(0.0, 0.0, 0.0, 0.0)

    def place(self, x: float, y: float, heading: float, speed: float) -> None:
        """Put the car at a pose, rolling straight (no slip, no yaw rate)."""
        self._state = SingleTrackState(x=x, y=y, heading=heading, vx=speed)
        self._publish()

    def step(self, steer_cmd: float, throttle: float) -> None:
        """One ``single_track.step``."""
        self._state = single_track.step(self._p, self._state, steer_cmd, throttle, self.friction)
        self._publish()

    @property
    def state(self) -> SingleTrackState:
        """The full dynamic state (body-frame velocities, yaw rate)."""
        return self._state

    def _publish(self) -> None:
        s = self._state
        self.x, self.y, self.heading, self.speed = s.x, s.y, s.heading, s.speed
        self.steer, self.lateral_accel, self.sideslip = s.steer, s.lateral_accel, s.sideslip


def is_valid_friction(friction: float) -> bool:
    """Whether ``friction`` is a road friction μ the dynamic car accepts, in (0, 1.5]."""
    return math.isfinite(friction) and 0.0 < friction <= MAX_FRICTION


def make_car(
    vehicle: str, kinematic: BicycleParams, dynamic: SingleTrackParams, friction: float
) -> KinematicCar | DynamicCar:
    """The car of a ``DrivingConfig``.

    Args:
        vehicle: ``"dynamic"`` or ``"kinematic"``.
        kinematic: Constants of the kinematic bicycle.
        dynamic: Constants of the single track.
        friction: Road friction μ [-] of the dynamic car, in (0, ``MAX_FRICTION``].

    Raises:
        ValueError: Unknown ``vehicle`` or ``friction`` out of range.
    """
    if not is_valid_friction(friction):
        raise ValueError(f"friction must lie in (0, {MAX_FRICTION}], got {friction}")
    if vehicle == "kinematic":
        return KinematicCar(kinematic)
    if vehicle == "dynamic":
        return DynamicCar(dynamic, friction)
    raise ValueError(f"vehicle must be one of {', '.join(VEHICLES)}, got {vehicle!r}")
