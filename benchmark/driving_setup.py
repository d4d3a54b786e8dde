"""The driving side of a run: env and expert for a ``RunConfig`` on a SUMO scenario."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym

from hfbench.config import RunConfig
from hfbench.envs import load_observation_plugins
from hfbench.oracles.expert import Expert
from hfbench.scenarios.driving_env import DrivingConfig, DrivingEnv
from hfbench.scenarios.driving_spec import DrivingSpec, load_spec, spec_from_net


def spec_for(config: RunConfig) -> DrivingSpec:
    """The scenario spec of a run: a catalogue scenario or the user's ``--net``."""
    if config.net is not None:
        return spec_from_net(Path(config.net), list(config.route) or None)
    return load_spec(config.scenario)


def driving_config_for(config: RunConfig) -> DrivingConfig:
    """The env configuration of a run (the paper's defaults but the observation mode)."""
    if config.encoder:
        return DrivingConfig(obs=config.obs, encoder=config.encoder)
    return DrivingConfig(obs=config.obs)


def make_driving_env_for(config: RunConfig) -> gym.Env:
    """The driving env of a run."""
    load_observation_plugins()
    return DrivingEnv(spec=spec_for(config), config=driving_config_for(config))


def make_driving_expert_for(config: RunConfig, env: gym.Env) -> Expert:
    """The simulated human of the run's condition (``steer-*`` or ``head-*``)."""
    from hfbench.oracles.driving_expert import expert_for_condition

    return expert_for_condition(
        config.condition, config.steer_oracle, config.head_oracle, config.bins
    )


def check_user_network(path: Path, route: tuple[str, ...]) -> tuple[str, ...]:
    """Validate a user network and route before any work; returns its observation modes.

    Raises:
        InvalidNetwork: Malformed network or no drivable route (a ``UserError``).
    """
    return spec_from_net(path, list(route) or None).observations
