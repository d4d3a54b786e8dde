"""From a run's config to the env it trains on and the expert that gives feedback.

The one path from a ``RunConfig`` to (env, expert), for both tracks: the trainer, the
thresholds and the CLI's checks all come through here. The condition
(``hfbench.protocol.conditions``)
names the expert's kind; ``EXPERT_BUILDERS`` maps each kind to the function that builds it.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym

from hfbench.oracles.experts.expert import Expert
from hfbench.oracles.experts.pendulum_expert import make_pendulum_expert
from hfbench.oracles.human_model.pendulum_hand import PendulumHandConfig
from hfbench.oracles.human_model.quantizer import Quantizer
from hfbench.protocol.conditions import (
    COMBINED_CHANNEL,
    Condition,
    Encoding,
    Track,
    conditions_of,
    get_condition,
)
from hfbench.protocol.config import RunConfig
from hfbench.scenarios.common.errors import InvalidNetwork, UserError
from hfbench.scenarios.envs.highway_tracks import HIGHWAY_VEHICLES, is_highway
from hfbench.scenarios.envs.pendulum import make_pendulum_env
from hfbench.scenarios.envs.registry import get_scenario
from hfbench.scenarios.envs.unwrapped import box_action_space
from hfbench.scenarios.sumo.lane_route import DEFAULT_VCLASS
from hfbench.scenarios.sumo.network import network_digest
from hfbench.scenarios.vehicle.cars import MAX_FRICTION, VEHICLES, is_valid_friction

if TYPE_CHECKING:
    from hfbench.scenarios.envs.driving_env import DrivingConfig
    from hfbench.scenarios.envs.driving_spec import DrivingSpec


def track_of(config: RunConfig) -> Track:
    """The track of the config's scenario (a user network is driving)."""
    if config.net is not None:
        return "driving"
    return get_scenario(config.scenario).kind


def conditions_for(config: RunConfig, every: bool = False) -> tuple[Condition, ...]:
    """The conditions of the config's scenario's default sweep (``every``: also those
    outside it), the baseline first."""
    return conditions_of(track_of(config), every)


def validate(config: RunConfig) -> None:
    """Check what the user chose before any work starts.

    Raises:
        UserError: Unknown scenario, condition or observation mode, or a bad number.
    """
    known = conditions_for(config, every=True)
    if config.condition not in {c.name for c in known}:
        raise UserError(
            f"condition {config.condition!r} does not apply to {config.scenario!r} "
            f"(choose from: {', '.join(c.name for c in known)})"
        )
    if config.net is None:
        observations = get_scenario(config.scenario).observations
        if config.obs not in observations:
            raise UserError(
                f"observation {config.obs!r} not offered by {config.scenario!r} "
                f"(choose from: {', '.join(observations)})"
            )
    for name in ("steps", "period", "bins"):
        if getattr(config, name) < 1:
            raise UserError(f"--{name.replace('_', '-')} must be a positive integer")
    if not 1 <= config.expert_acts <= config.period:
        raise UserError("--expert-acts must be between 1 and --period")
    if config.feedback_steps < 0:
        raise UserError("--feedback-steps must be >= 0")
    # highway-env's scenarios drive its own car (RunConfig sets it, ``HighwayTrack.vehicle``).
    vehicles = HIGHWAY_VEHICLES if is_highway(config.scenario) else VEHICLES
    if config.vehicle not in vehicles:
        raise UserError(f"--vehicle must be one of {', '.join(vehicles)}, got {config.vehicle!r}")
    if not is_valid_friction(config.friction):
        raise UserError(f"--friction must lie in (0, {MAX_FRICTION}], got {config.friction}")


def spec_for(config: RunConfig) -> DrivingSpec:
    """The driving scenario spec of a run: a catalogue scenario or the user's ``--net``."""
    from hfbench.scenarios.envs.driving_spec import load_spec, spec_from_net

    if config.net is not None:
        check_network_unchanged(Path(config.net), config.net_sha256)
        return spec_from_net(Path(config.net), list(config.route) or None, config.vclass)
    return load_spec(config.scenario)


def make_env(config: RunConfig, render_mode: str | None = None) -> gym.Env:
    """The training env of a run (a new one per call); ``render_mode`` as Gymnasium's."""
    if track_of(config) == "pendulum":
        return make_pendulum_env(render_mode=render_mode)
    if is_highway(config.scenario):
        from hfbench.scenarios.highway.adapter import HighwayDrivingEnv

        return HighwayDrivingEnv(config.scenario, driving_config(config), render_mode)
    from hfbench.scenarios.envs.driving_env import DrivingEnv

    return DrivingEnv(spec=spec_for(config), config=driving_config(config), render_mode=render_mode)


def driving_config(config: RunConfig) -> DrivingConfig:
    """The driving env's config of a run: observation, encoder, vehicle and friction."""
    from hfbench.scenarios.envs.driving_env import DrivingConfig

    encoder: dict[str, Any] = {"encoder": config.encoder} if config.encoder else {}
    return DrivingConfig(
        obs=config.obs, vehicle=config.vehicle, friction=config.friction, **encoder
    )


def _pendulum_expert(condition: Condition, config: RunConfig, env: gym.Env) -> Expert:
    quantizer = None
    if condition.encoding == "discrete":
        space = box_action_space(env)
        quantizer = Quantizer(float(space.low[0]), float(space.high[0]), config.bins)
    # A shipped level's hand (--channel-profile typical); none: the ideal LQR, bit for bit.
    hand = PendulumHandConfig(**dict(config.channel_params))
    return make_pendulum_expert(env, hand, quantizer)


def _driving_expert(condition: Condition, config: RunConfig, env: gym.Env) -> Expert:
    from hfbench.oracles.experts.driving_expert import make_driving_expert
    from hfbench.oracles.human_model.channels import HeadChannelConfig, SteerChannelConfig

    assert condition.channel is not None and condition.encoding is not None
    if condition.channel == COMBINED_CHANNEL:
        return _combined_expert(condition.encoding, config)
    oracle = config.steer_oracle if condition.channel == "steer" else config.head_oracle
    steer = head = None
    if config.channel_params:  # a person's twin (--channel-profile) for this channel
        params = dict(config.channel_params)
        if condition.channel == "steer":
            steer = SteerChannelConfig(**params)
        else:
            head = HeadChannelConfig(**params)
    return make_driving_expert(
        condition.channel, condition.encoding, oracle, config.bins, steer, head
    )


def _combined_expert(encoding: Encoding, config: RunConfig) -> Expert:
    from hfbench.oracles.experts.driving_expert import CombinedDrivingExpert, make_driving_expert

    steer = make_driving_expert("steer", encoding, config.steer_oracle, config.bins)
    head = make_driving_expert("head", encoding, config.head_oracle, config.bins)
    return CombinedDrivingExpert(steer, head, Quantizer(-1.0, 1.0, config.bins))


# The builder of each kind of expert a condition may name (``Condition.expert``).
EXPERT_BUILDERS: dict[str, Callable[[Condition, RunConfig, gym.Env], Expert]] = {
    "pendulum_lqr": _pendulum_expert,
    "driving_human": _driving_expert,
}


def make_expert(config: RunConfig, env: gym.Env) -> Expert | None:
    """The expert of the run's condition, or None for the baseline.

    Raises:
        UserError: Unknown condition.
    """
    condition = get_condition(config.condition)
    if condition.expert is None:
        return None
    return EXPERT_BUILDERS[condition.expert](condition, config, env)


def check_user_network(
    path: Path, route: tuple[str, ...], vclass: str = DEFAULT_VCLASS
) -> tuple[str, ...]:
    """Validate a user network and route before any work; returns its observation modes.

    Raises:
        InvalidNetwork: Malformed network or no drivable route (a ``UserError``).
    """
    from hfbench.scenarios.envs.driving_spec import spec_from_net

    return spec_from_net(path, list(route) or None, vclass).observations


def check_network_unchanged(path: Path, sha256: str | None) -> None:
    """Refuse to train on a network edited since its run ids were made.

    Raises:
        InvalidNetwork: The file's content no longer has the digest ``sha256``.
    """
    if sha256 is not None and network_digest(path) != sha256:
        raise InvalidNetwork(f"{path} changed since the sweep was planned; run it again")
