"""One observation default: the env ids observe what ``hfbench run`` trains on."""

from __future__ import annotations

import gymnasium as gym
import pytest

import hfbench  # noqa: F401 - registers the env ids
from hfbench.cli.cmd_run import build_configs
from hfbench.cli.entry import build_parser
from hfbench.protocol.config import TRAINERS, RunConfig, default_of
from hfbench.scenarios.envs.driving_registration import DEFAULT_OBSERVATION, DRIVING_ENV_IDS
from hfbench.scenarios.envs.registry import get_scenario


@pytest.mark.parametrize("name", sorted(DRIVING_ENV_IDS))
def test_env_id_and_run_default_to_the_same_observation(name: str) -> None:
    args = build_parser().parse_args(["run", "--scenario", name, "--conditions", "sac"])
    (config,) = build_configs(args)[:1]
    assert config.obs == DEFAULT_OBSERVATION == get_scenario(name).observations[0]
    spec = gym.spec(DRIVING_ENV_IDS[name])
    assert spec.kwargs["config"]["obs"] == DEFAULT_OBSERVATION


def test_env_id_builds_the_latent_observation() -> None:
    env = gym.make(DRIVING_ENV_IDS["curvy_loop"])
    try:
        obs, _ = env.reset(seed=0)
        assert env.unwrapped.config.obs == "latent"
        assert obs.shape == (env.unwrapped.config.latent_size,)
    finally:
        env.close()


def test_run_takes_its_defaults_from_run_config() -> None:
    """Each default of ``hfbench run`` is ``RunConfig``'s own: the two cannot disagree."""
    args = build_parser().parse_args(["run", "--scenario", "curvy_loop", "--conditions", "sac"])
    (config,) = build_configs(args)[:1]
    plain = RunConfig(scenario="curvy_loop", condition="sac", seed=0, steps=1)
    for name in ("trainer", "steer_oracle", "head_oracle", "expert_acts", "vehicle", "friction"):
        assert getattr(config, name) == getattr(plain, name) == default_of(name), name
    assert config.trainer == TRAINERS[0] == "batched"
