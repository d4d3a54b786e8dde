"""The expert's throttle: the scenario's cruise speed, slowed for the curves ahead.

The ego's throttle commands a target speed ``throttle * max_speed``
(``hfbench.scenarios.vehicle``) and the env adds ``throttle_offset`` to every executed
throttle (paper, Sec. 5.1: +0.2). The command that holds a target speed ``v`` is therefore
``v / max_speed - offset``, plus an optional proportional correction of the speed error.

A careful driver does not take a curve at the cruise speed whatever its radius: on a
road of friction μ the target is the cruise speed capped by a speed profile that keeps
the lateral acceleration at ``comfort_share`` of μ g, ``v_curve(s) = sqrt(share μ g / |κ(s)|)``,
and that leaves room to brake at ``comfort_decel`` for the curves within the preview
(``v(d) = sqrt(v_curve(s + d)² + 2 b max(d - v τ, 0))``, τ the car's speed-loop lag). On
the kinematic car (friction ``inf`` in ``DrivingState``) the profile never binds and the
expert cruises, as before. Commands are clipped to ``[state.min_throttle, 1]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hfbench.scenarios.common.scalar import clamp
from hfbench.scenarios.envs.driving_env import DrivingState
from hfbench.scenarios.vehicle.single_track import GRAVITY


@dataclass(frozen=True)
class SpeedKeeperConfig:
    """Constants of the speed keeper.

    Attributes:
        gain: Extra command per m/s of speed error [s/m], ≥ 0; 0 leaves the tracking to
            the car's own speed loop, which already converges on the target.
        comfort_share: Share of the road's grip μ g a careful driver uses in a curve [-],
            in (0, 1]; 0.4 keeps about 3.9 m/s² on dry asphalt (drivers' comfortable
            lateral acceleration is about 0.3-0.4 g).
        comfort_decel: Braking a careful driver plans with [m/s²], > 0.
        speed_lag: Time constant of the car's speed loop [s], ≥ 0 (1 / speed_gain).
        preview: Longest distance ahead whose curvature the profile reads [m], ≥ 0.
        preview_step: Spacing of the curvature samples ahead [m], > 0.
    """

    gain: float = 0.0
    comfort_share: float = 0.4
    comfort_decel: float = 2.5
    speed_lag: float = 1.0
    preview: float = 60.0
    preview_step: float = 2.0

    def __post_init__(self) -> None:
        if not 0.0 < self.comfort_share <= 1.0:
            raise ValueError(f"comfort_share must lie in (0, 1], got {self.comfort_share}")
        if self.comfort_decel <= 0 or self.preview_step <= 0 or self.preview < 0:
            raise ValueError("need comfort_decel > 0, preview_step > 0 and preview >= 0")
        if self.gain < 0 or self.speed_lag < 0:
            raise ValueError("need gain >= 0 and speed_lag >= 0")


class SpeedKeeper:
    """Throttle oracle: ``state.cruise_speed``, capped by the curvature speed profile.

    Args:
        config: Constants; defaults to ``SpeedKeeperConfig()``.
    """

    def __init__(self, config: SpeedKeeperConfig | None = None) -> None:
        self.config = config if config is not None else SpeedKeeperConfig()

    def target_speed(self, state: DrivingState) -> float:
        """The speed a careful driver aims at here [m/s], ≤ ``state.cruise_speed``."""
        c = self.config
        if not math.isfinite(state.friction):
            return state.cruise_speed
        grip = c.comfort_share * state.friction * GRAVITY
        target = state.cruise_speed
        margin = state.speed * c.speed_lag
        steps = int(c.preview / c.preview_step)
        for k in range(steps + 1):
            d = k * c.preview_step
            curvature = abs(state.road.curvature_fast(state.s + d))
            if curvature <= 1e-9:
                continue
            v_curve_sq = grip / curvature
            room = max(d - margin, 0.0)
            target = min(target, math.sqrt(v_curve_sq + 2.0 * c.comfort_decel * room))
        return target

    def throttle(self, state: DrivingState) -> float:
        """Throttle command in ``[state.min_throttle, 1]``; the env executes command +
        ``state.throttle_offset``."""
        c = self.config
        target = self.target_speed(state)
        command = target / state.max_speed + c.gain * (target - state.speed)
        return clamp(command - state.throttle_offset, state.min_throttle, 1.0)
