"""The driving ids configured the ecosystem's way: plain-dict configs (highway-env, RL Zoo's
``--env-kwargs``), an ``EnvSpec`` JSON round trip (Minari keeps a dataset's env that way),
and the step limit in ``spec.max_episode_steps``."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.registration import EnvSpec

from hfbench.scenarios.envs.driving_env import DrivingConfig, DrivingEnv
from hfbench.scenarios.envs.driving_registration import (
    DEFAULT_OBSERVATION,
    DRIVING_ENV_IDS,
    register_driving_envs,
)
from hfbench.scenarios.envs.driving_spec import load_spec

IDS = register_driving_envs()


def _steps(env: gym.Env, n: int, throttle: float = 0.3) -> list[tuple]:
    env.reset(seed=3)
    out = []
    for _ in range(n):
        action = np.array([0.0, throttle], dtype=np.float32)
        obs, reward, terminated, truncated, _ = env.step(action)
        out.append((obs.copy(), reward, terminated, truncated))
    return out


@pytest.mark.parametrize("env_id", IDS)
def test_make_with_a_plain_dict_config_and_its_json_round_trip(env_id: str) -> None:
    env = gym.make(env_id, config={"obs": "truth"})
    try:
        assert env.unwrapped.config == DrivingConfig(obs="truth")
        assert env.observation_space.shape == (3 + len(DrivingConfig().preview_distances),)
        text = env.spec.to_json()  # plain JSON: no dataclass in the kwargs
        first = _steps(env, 5)
    finally:
        env.close()  # libsumo holds one traffic simulation per process
    again = gym.make(EnvSpec.from_json(text))
    try:
        assert again.unwrapped.config == DrivingConfig(obs="truth")
        assert again.spec.max_episode_steps == gym.spec(env_id).max_episode_steps
        for a, b in zip(first, _steps(again, 5), strict=True):
            np.testing.assert_array_equal(a[0], b[0])
            assert a[1:] == b[1:]
    finally:
        again.close()


def test_dict_keys_go_over_the_ids_defaults_nested_and_lists_too() -> None:
    env = gym.make(
        "hfbench/SBends-v2",
        config={"throttle_offset": 0.0, "preview_distances": [10.0], "car": {"wheelbase": 2.6}},
    )
    try:
        cfg = env.unwrapped.config
        assert cfg.obs == DEFAULT_OBSERVATION  # the id's default, not DrivingConfig's truth
        assert cfg.preview_distances == (10.0,) and cfg.car.wheelbase == 2.6
        assert cfg.camera == DrivingConfig().camera
    finally:
        env.close()


def test_unknown_config_keys_are_named() -> None:
    with pytest.raises(ValueError, match=r"'obss'.*known: .*obs"):
        DrivingEnv("curvy_loop", {"obss": "truth"})
    with pytest.raises(ValueError, match=r"config\.car.*'wheel_base'"):
        gym.make("hfbench/CurvyLoop-v2", config={"obs": "truth", "car": {"wheel_base": 2.0}})


@pytest.mark.parametrize("name", sorted(DRIVING_ENV_IDS))
def test_spec_max_episode_steps_is_the_scenarios_step_limit(name: str) -> None:
    spec = gym.spec(DRIVING_ENV_IDS[name])
    assert spec.max_episode_steps == load_spec(name).max_steps
    env = gym.make(spec.id, config={"obs": "truth"})
    try:
        assert env.unwrapped.max_steps == spec.max_episode_steps  # one limit, both ends
    finally:
        env.close()


def test_the_env_and_the_time_limit_truncate_on_the_same_step() -> None:
    still = {"obs": "truth", "max_steps": 25, "spawn_speed": 0.0, "throttle_offset": 0.0}
    env = gym.make("hfbench/CurvyLoop-v2", config=still, max_episode_steps=25)
    try:  # standing still: no lap, no crash, and a stall takes longer than 25 steps
        ends = [(terminated, truncated) for *_, terminated, truncated in _steps(env, 25, 0.0)]
        assert ends[-1] == (False, True) and not any(t for _, t in ends[:-1])
        assert env.unwrapped._steps == 25  # the env's own count says it truncated there
    finally:
        env.close()
