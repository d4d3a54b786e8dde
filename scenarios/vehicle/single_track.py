"""Single-track (bicycle) model with tyres that saturate: a car that obeys friction.

The equations are CommonRoad's single-track model (``vehicle_dynamics_st`` of
commonroad-vehicle-models, reference point the centre of gravity, load transfer from the
longitudinal acceleration) with one change: CommonRoad's lateral tyre force is linear in
the slip angle, ``F_y = C_S μ F_z α``, without a peak, so a car on it never slides off.
Here each axle's force follows Pacejka's simplified magic formula with the same slope at
``α = 0``,

    ``F_y = D sin(C atan(B α))``,  ``D = μ F_z``,  ``B C D = k_y F_z``,

and a friction circle couples it to the axle's longitudinal force: the lateral capacity
is ``sqrt((μ F_z)² - F_x²)``. Below the tyres' linear range (a gentle curve at cruise
speed) the model is CommonRoad's, and it agrees with the kinematic bicycle; beyond
``μ g`` of lateral acceleration the axles saturate and the car understeers (front) or
spins (rear) off the road.

Longitudinal motion keeps the kinematic car's interface: the throttle in [0, 1] commands
a target speed ``throttle * max_speed``, tracked with gain ``speed_gain`` and the
acceleration clipped to [min_accel, max_accel]; the tyres then deliver at most ``μ F_z``
per axle. The force is split between the axles in proportion to their load (so both
reach their limit together) and acts along each axle's wheels: every tyre's force stays
inside its friction circle, so the car's acceleration never exceeds ``μ g``.

Integration: explicit Euler on ``substeps`` sub-steps of the 0.1 s control period
(10 ms each by default: stable down to the switch speed, where the lateral dynamics are
stiffest). Below ``switch_speed`` the tyre slip angles are ill-defined and the car moves
as the kinematic bicycle at its centre of gravity (as CommonRoad does below 0.1 m/s).

Parameters: CommonRoad's vehicle 2 (a BMW 320i: mass, yaw inertia, axle distances,
centre-of-gravity height, tyre stiffness ``-p_ky1`` and shape ``p_cy1``); the test suite
checks them against ``vehiclemodels.parameters_vehicle2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hfbench.scenarios.common.scalar import clamp, wrap_angle
from hfbench.scenarios.vehicle.kinematic_bicycle import DT

GRAVITY = 9.81  # [m/s²]


@dataclass(frozen=True)
class SingleTrackParams:
    """Constants of the friction-limited ego car (CommonRoad vehicle 2, BMW 320i).

    Attributes:
        mass: Vehicle mass m [kg].
        yaw_inertia: Moment of inertia about the vertical axis I_z [kg m²].
        cg_to_front: Distance from the centre of gravity to the front axle l_f [m].
        cg_to_rear: Distance from the centre of gravity to the rear axle l_r [m].
        cg_height: Height of the centre of gravity h [m] (load transfer).
        tyre_stiffness: Lateral stiffness per unit load k_y [1/rad] (CommonRoad ``-p_ky1``):
            ``dF_y/dα = k_y F_z`` at zero slip.
        tyre_shape: Magic-formula shape factor C [-] (CommonRoad ``p_cy1``), in (1, 2).
        max_steer: Road-wheel angle at steer command ±1 [rad] (the kinematic car's).
        max_accel: Largest commanded acceleration [m/s²].
        min_accel: Largest commanded braking, negative [m/s²].
        max_speed: Target speed at throttle 1 [m/s].
        speed_gain: Gain of the speed tracking [1/s].
        max_steer_rate: Fastest change of the road-wheel angle [rad/s]; ``inf`` makes
            steering instantaneous (the kinematic car's default).
        length: Body length [m] (collision box, SUMO vehicle).
        width: Body width [m].
        dt: Control period [s].
        substeps: Euler sub-steps per control period, ≥ 1.
        switch_speed: Below this speed the car moves kinematically [m/s], > 0.
    """

    mass: float = 1093.3
    yaw_inertia: float = 1791.6
    cg_to_front: float = 1.156
    cg_to_rear: float = 1.423
    cg_height: float = 0.614
    tyre_stiffness: float = 21.92
    tyre_shape: float = 1.3507
    max_steer: float = 0.6
    max_accel: float = 3.0
    min_accel: float = -6.0
    max_speed: float = 50.0
    speed_gain: float = 1.0
    max_steer_rate: float = math.inf
    length: float = 4.508
    width: float = 1.61
    dt: float = DT
    substeps: int = 10
    switch_speed: float = 2.0

    def __post_init__(self) -> None:
        positive = ("mass", "yaw_inertia", "cg_to_front", "cg_to_rear", "tyre_stiffness")
        for name in (*positive, "max_steer", "max_speed", "dt", "switch_speed", "length"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"SingleTrackParams.{name} must be finite and > 0, got {value}")
        if not 1.0 < self.tyre_shape < 2.0:
            raise ValueError(
                f"SingleTrackParams.tyre_shape must lie in (1, 2), got {self.tyre_shape}"
            )
        if self.substeps < 1:
            raise ValueError(f"SingleTrackParams.substeps must be >= 1, got {self.substeps}")

    @property
    def wheelbase(self) -> float:
        """Distance between the axles L = l_f + l_r [m]."""
        return self.cg_to_front + self.cg_to_rear

    @property
    def accel_range(self) -> float:
        """``max_accel - min_accel`` [m/s²], the reward's denominator (paper, eq. 11)."""
        return self.max_accel - self.min_accel


@dataclass
class SingleTrackState:
    """The dynamic car's state (centre of gravity, body frame velocities).

    Attributes:
        x: Centre x [m].
        y: Centre y [m].
        heading: Yaw angle ψ [rad], counter-clockwise from +x.
        vx: Longitudinal velocity in the body frame [m/s], ≥ 0.
        vy: Lateral velocity in the body frame [m/s], positive left.
        yaw_rate: dψ/dt [rad/s].
        steer: Road-wheel angle δ [rad].
        lateral_accel: Lateral acceleration in the last sub-step, perpendicular to the
            body [m/s²] (from the tyre forces: ≤ μ g by construction).
        longitudinal_accel: Acceleration along the body in the last sub-step [m/s²].
    """

    x: float = 0.0
    y: float = 0.0
    heading: float = 0.0
    vx: float = 0.0
    vy: float = 0.0
    yaw_rate: float = 0.0
    steer: float = 0.0
    lateral_accel: float = 0.0
    longitudinal_accel: float = 0.0

    @property
    def speed(self) -> float:
        """Speed of the centre of gravity [m/s], ≥ 0."""
        return math.hypot(self.vx, self.vy)

    @property
    def sideslip(self) -> float:
        """Angle between the velocity and the body's axis β [rad] (0 at rest)."""
        return math.atan2(self.vy, self.vx) if self.vx > 0.0 else 0.0


def tyre_force(slip: float, load: float, mu: float, p: SingleTrackParams, fx: float) -> float:
    """Lateral force of one axle [N] (magic formula inside the friction circle).

    Args:
        slip: Slip angle α [rad].
        load: Normal load F_z [N], ≥ 0.
        mu: Road friction coefficient [-], > 0.
        p: Car constants (stiffness and shape).
        fx: The axle's longitudinal force [N]; it uses part of the friction circle.

    Returns:
        F_y [N], of the sign of ``slip``, |F_y| ≤ sqrt((μ F_z)² - F_x²).
    """
    peak = mu * load
    if peak <= 0.0:
        return 0.0
    c = p.tyre_shape
    b = p.tyre_stiffness * load / (c * peak)
    # Past the peak the formula falls again; a real tyre stays near its peak while sliding.
    bx = min(b * abs(slip), math.tan(0.5 * math.pi / c))
    pure = peak * math.sin(c * math.atan(bx))
    share = 1.0 - (fx / peak) ** 2
    capacity = math.sqrt(share) if share > 0.0 else 0.0
    return math.copysign(pure * capacity, slip)


def step(
    p: SingleTrackParams, s: SingleTrackState, steer_cmd: float, throttle: float, mu: float
) -> SingleTrackState:
    """Advance the car by one control period ``p.dt`` (``p.substeps`` Euler sub-steps).

    Args:
        p: Car constants.
        s: State before the step (not modified).
        steer_cmd: Steering command in [-1, 1], positive to the left (clipped).
        throttle: Executed throttle in [0, 1] (clipped).
        mu: Road friction coefficient [-], > 0.

    Returns:
        The state after the step.
    """
    steer_cmd = clamp(steer_cmd, -1.0, 1.0)
    throttle = clamp(throttle, 0.0, 1.0)
    target = steer_cmd * p.max_steer
    limit = p.max_steer_rate * p.dt
    delta = s.steer + (-limit if target - s.steer < -limit else min(target - s.steer, limit))
    x, y, psi, vx, vy, r = s.x, s.y, s.heading, s.vx, s.vy, s.yaw_rate
    h = p.dt / p.substeps
    m, lf, lr = p.mass, p.cg_to_front, p.cg_to_rear
    wheelbase = lf + lr
    cos_d, sin_d, tan_d = math.cos(delta), math.sin(delta), math.tan(delta)
    ay = ax = 0.0
    for _ in range(p.substeps):
        accel = clamp(p.speed_gain * (throttle * p.max_speed - vx), p.min_accel, p.max_accel)
        # Load transfer from the commanded acceleration (CommonRoad's ST model).
        fzf = m * (GRAVITY * lr - accel * p.cg_height) / wheelbase
        fzr = m * (GRAVITY * lf + accel * p.cg_height) / wheelbase
        fzf, fzr = max(fzf, 0.0), max(fzr, 0.0)
        grip = mu * (fzf + fzr)
        fx = clamp(m * accel, -grip, grip)
        fxf, fxr = fx * fzf / (fzf + fzr), fx * fzr / (fzf + fzr)
        if vx < p.switch_speed:
            # Kinematic bicycle at the centre of gravity; slip angles are ill-defined here.
            beta = math.atan(lr / wheelbase * tan_d)
            speed = math.hypot(vx, vy) + fx / m * h
            speed = max(speed, 0.0)
            r = speed * math.cos(beta) * tan_d / wheelbase
            vx, vy = speed * math.cos(beta), speed * math.sin(beta)
            ax, ay = fx / m, speed * r
        else:
            alpha_f = delta - math.atan2(vy + lf * r, vx)
            alpha_r = -math.atan2(vy - lr * r, vx)
            fyf = tyre_force(alpha_f, fzf, mu, p, fxf)
            fyr = tyre_force(alpha_r, fzr, mu, p, fxr)
            front_x = fxf * cos_d - fyf * sin_d
            front_y = fxf * sin_d + fyf * cos_d
            ax = (front_x + fxr) / m
            ay = (front_y + fyr) / m
            dr = (lf * front_y - lr * fyr) / p.yaw_inertia
            vx, vy = vx + (ax + r * vy) * h, vy + (ay - r * vx) * h
            r += dr * h
            vx = max(vx, 0.0)
        cos_p, sin_p = math.cos(psi), math.sin(psi)
        x += (vx * cos_p - vy * sin_p) * h
        y += (vx * sin_p + vy * cos_p) * h
        psi += r * h
    return SingleTrackState(x, y, wrap_angle(psi), vx, vy, r, delta, ay, ax)


def steady_throttle(p: SingleTrackParams, speed: float) -> float:
    """Executed throttle that holds ``speed`` [m/s] constant."""
    return clamp(speed / p.max_speed, 0.0, 1.0)
