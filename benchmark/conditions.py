"""From a run's config to the env it trains on and the expert that gives feedback."""

from __future__ import annotations

import gymnasium as gym

from hfbench.config import RunConfig
from hfbench.oracles.expert import Expert, OracleExpert
from hfbench.oracles.pendulum_lqr import PendulumLQR
from hfbench.oracles.quantizer import Quantizer
from hfbench.scenarios.errors import UserError
from hfbench.scenarios.pendulum import make_pendulum_env
from hfbench.scenarios.registry import DRIVING_CONDITIONS, get_scenario


def conditions_for(config: RunConfig) -> tuple[str, ...]:
    """The conditions that apply to the config's scenario (user networks are driving)."""
    if config.net is not None:
        return DRIVING_CONDITIONS
    return get_scenario(config.scenario).conditions


def validate(config: RunConfig) -> None:
    """Check what the user chose before any work starts.

    Raises:
        UserError: Unknown scenario, condition or observation mode, or a bad number.
    """
    known = conditions_for(config)
    if config.condition not in known:
        raise UserError(
            f"condition {config.condition!r} does not apply to {config.scenario!r} "
            f"(choose from: {', '.join(known)})"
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


def make_env(config: RunConfig) -> gym.Env:
    """The training env of a run (a new one per call)."""
    if config.net is None and get_scenario(config.scenario).kind == "pendulum":
        return make_pendulum_env()
    from hfbench.driving_setup import make_driving_env_for

    return make_driving_env_for(config)


def make_expert(config: RunConfig, env: gym.Env) -> Expert | None:
    """The expert of the run's condition, or None for ``sac``."""
    if config.condition == "sac":
        return None
    if config.net is None and get_scenario(config.scenario).kind == "pendulum":
        space = env.action_space
        quantizer = None
        if config.condition == "oracle-discrete":
            quantizer = Quantizer(float(space.low[0]), float(space.high[0]), config.bins)
        return OracleExpert(PendulumLQR(env), quantizer)
    from hfbench.driving_setup import make_driving_expert_for

    return make_driving_expert_for(config, env)
