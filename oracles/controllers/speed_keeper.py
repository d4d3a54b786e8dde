"""The expert's throttle: hold the scenario's cruise speed through the env's throttle offset.

The ego's throttle commands a target speed ``throttle * max_speed`` (``scenarios/bicycle``)
and the env adds ``throttle_offset`` to every executed throttle (paper, Sec. 5.1: +0.2).
The command that holds ``cruise_speed`` is therefore ``cruise_speed / max_speed - offset``
(0 with the defaults: the offset alone cruises at 10 m/s), plus an optional proportional
correction of the speed error. Commands are clipped to [0, 1]: a cruise speed below
``offset * max_speed`` cannot be held, and the car then runs at that floor.
"""

from __future__ import annotations

from dataclasses import dataclass

from hfbench.scenarios.common.scalar import clamp
from hfbench.scenarios.envs.driving_env import DrivingState
from hfbench.scenarios.vehicle.kinematic_bicycle import BicycleParams


@dataclass(frozen=True)
class SpeedKeeperConfig:
    """Constants of the speed keeper.

    Attributes:
        max_speed: The car's speed at executed throttle 1 [m/s] (``BicycleParams``'s);
            ``DrivingState`` does not carry it.
        gain: Extra command per m/s of speed error [s/m], ≥ 0; 0 leaves the tracking to
            the car's own speed loop, which already converges on the target.
    """

    max_speed: float = BicycleParams().max_speed
    gain: float = 0.0


class SpeedKeeper:
    """Throttle oracle holding ``state.cruise_speed``.

    Args:
        config: Constants; defaults to ``SpeedKeeperConfig()``.
    """

    def __init__(self, config: SpeedKeeperConfig | None = None) -> None:
        self.config = config if config is not None else SpeedKeeperConfig()

    def throttle(self, state: DrivingState) -> float:
        """Throttle command in [0, 1]; the env executes command + ``state.throttle_offset``."""
        c = self.config
        target = state.cruise_speed / c.max_speed
        command = target + c.gain * (state.cruise_speed - state.speed) - state.throttle_offset
        return clamp(command, 0.0, 1.0)
