"""LQR lane keeping on the lateral error dynamics of the kinematic bicycle.

Error state ``x = [e_y, e_ψ + β_ff]``: the lateral offset [m] (positive left) and the
heading error [rad] plus the slip ``β_ff`` of the feed-forward wheel angle. The centre of
gravity moves along ``heading + β`` (``scenarios/bicycle``), so on a curve driven exactly
the car's heading error is ``-β_ff``, not 0; shifting the heading error by ``β_ff`` makes
``x = 0`` the exact steady state, and the feedback needs no integral to reach it.

Linearised about the feed-forward wheel angle ``δ_ff = wheelbase * κ`` (the kinematic
bicycle's steady-state angle for curvature κ, to first order) with ``u = δ - δ_ff`` and
``dβ/dδ = 1/2`` at ``δ = 0``::

    d e_y / dt = v (e_ψ + β) ≈ v x2 + (v / 2) u
    d e_ψ / dt = (2 v / L) sin β - v κ ≈ (v / L) u

Discretised with a zero-order hold at the env's dt, the discrete Riccati equation
(``scipy.linalg.solve_discrete_are``) gives the gain K and ``δ = δ_ff - K x``. The gain
depends on speed; it is computed once per speed rounded to ``speed_resolution`` and
cached (the cars cruise at a few speeds, so the cache stays small).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.linalg import expm, solve_discrete_are

from hfbench.oracles.controllers.pure_pursuit import slip_angle
from hfbench.scenarios.common.scalar import clamp, wrap_angle
from hfbench.scenarios.envs.driving_env import DrivingState

MIN_DESIGN_SPEED = 0.5  # [m/s] the lateral dynamics lose controllability at v = 0


@dataclass(frozen=True)
class LateralLQRConfig:
    """Weights and schedule of the lateral LQR.

    Attributes:
        lateral_cost: Q weight of the lateral offset [1/m²], > 0.
        heading_cost: Q weight of the (slip-shifted) heading error [1/rad²], ≥ 0.
        steer_cost: R weight of the wheel-angle correction [1/rad²], > 0; 30 keeps the
            loop well damped behind the wheel's 0.2 s reaction delay (10 oscillates).
        speed_resolution: Speed step of the gain cache [m/s], > 0.
        preview_time: The feed-forward reads the curvature this far ahead [s] (speed ×
            time metres), ≥ 0; compensates the curvature window and one step of motion.
    """

    lateral_cost: float = 1.0
    heading_cost: float = 1.0
    steer_cost: float = 30.0
    speed_resolution: float = 0.1
    preview_time: float = 0.1

    def __post_init__(self) -> None:
        if self.lateral_cost <= 0 or self.heading_cost < 0 or self.steer_cost <= 0:
            raise ValueError("need lateral_cost > 0, heading_cost >= 0, steer_cost > 0")
        if self.speed_resolution <= 0 or self.preview_time < 0:
            raise ValueError("need speed_resolution > 0 and preview_time >= 0")


def lateral_model(speed: float, dt: float, wheelbase: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation of the lateral error dynamics.

    Args:
        speed: Design speed [m/s], > 0.
        dt: Control step [s].
        wheelbase: [m].

    Returns:
        ``(A, B)`` of shapes (2, 2) and (2, 1) for ``x = [e_y, e_ψ + β_ff]`` and
        ``u = δ - δ_ff`` [rad].
    """
    a_c = np.array([[0.0, speed], [0.0, 0.0]])
    b_c = np.array([[0.5 * speed], [speed / wheelbase]])
    block = np.zeros((3, 3))
    block[:2, :2], block[:2, 2:] = a_c, b_c
    m = expm(block * dt)
    return m[:2, :2], m[:2, 2:]


def dlqr_gain(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Infinite-horizon discrete LQR gain ``K`` (shape (m, n)) with ``u = -K x``."""
    p = solve_discrete_are(a, b, q, r)
    return np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)


@lru_cache(maxsize=4096)
def _cached_gain(
    speed: float, dt: float, wheelbase: float, q_y: float, q_psi: float, r: float
) -> tuple[float, float]:
    a, b = lateral_model(speed, dt, wheelbase)
    k = dlqr_gain(a, b, np.diag([q_y, q_psi]), np.array([[r]]))
    return float(k[0, 0]), float(k[0, 1])


class LateralLQR:
    """Speed-scheduled LQR steering oracle with curvature feed-forward.

    Args:
        config: Weights and schedule; defaults to ``LateralLQRConfig()``.
    """

    def __init__(self, config: LateralLQRConfig | None = None) -> None:
        self.config = config if config is not None else LateralLQRConfig()

    def design_speed(self, speed: float) -> float:
        """The speed [m/s] whose gain is used at ``speed``: rounded to the cache step."""
        res = self.config.speed_resolution
        return max(round(max(speed, 0.0) / res) * res, MIN_DESIGN_SPEED)

    def gain(self, speed: float, dt: float, wheelbase: float) -> np.ndarray:
        """LQR gain K, shape (1, 2), at ``speed`` [m/s] for step ``dt`` [s] and ``wheelbase``
        [m]."""
        c = self.config
        k = _cached_gain(
            self.design_speed(speed), dt, wheelbase, c.lateral_cost, c.heading_cost, c.steer_cost
        )
        return np.array([k])

    def wheel_angle(self, state: DrivingState) -> float:
        """Road-wheel angle [rad], not clipped: feed-forward minus LQR feedback."""
        c = self.config
        k_y, k_psi = _cached_gain(
            self.design_speed(state.speed),
            state.dt,
            state.wheelbase,
            c.lateral_cost,
            c.heading_cost,
            c.steer_cost,
        )
        preview = max(state.speed, 0.0) * c.preview_time
        curvature = state.road.curvature_fast(state.s + preview) if preview else state.curvature
        delta_ff = state.wheelbase * curvature
        heading = state.heading_error + slip_angle(delta_ff)
        heading = wrap_angle(heading)
        return delta_ff - (k_y * state.lateral + k_psi * heading)

    def steer(self, state: DrivingState) -> float:
        """Steering command in [-1, 1]: road-wheel angle / ``max_steer``, clipped."""
        command = self.wheel_angle(state) / state.max_steer
        return clamp(command, -1.0, 1.0)
