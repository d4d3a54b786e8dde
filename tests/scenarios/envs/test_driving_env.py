"""The driving environment: reward, ends, laps, determinism, Gymnasium contract."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from hfbench.oracles.controllers.speed_keeper import SpeedKeeper
from hfbench.scenarios.envs.driving_env import DrivingConfig, DrivingEnv, DrivingState
from hfbench.scenarios.envs.driving_registration import register_driving_envs

IDS = register_driving_envs()
NO_TRAFFIC_IDS = [i for i in IDS if "Traffic" not in i]
KEEPER = SpeedKeeper()


def p_controller(obs: np.ndarray, env: DrivingEnv, throttle: float = 0.0) -> np.ndarray:
    """Steer from the truth observation: curvature feed-forward + lateral/heading feedback."""
    lateral, heading_error, _speed, k_ahead = obs[0], obs[1], obs[2], obs[3]
    delta = math.atan(env.car.wheelbase * k_ahead) - 0.3 * lateral - 1.0 * heading_error
    return np.array([delta / env.car.max_steer, throttle], dtype=np.float32)


def drive(env: DrivingEnv, obs: np.ndarray, steps: int) -> tuple[float, int, bool, bool, dict]:
    total, n, term, trunc, info = 0.0, 0, False, False, {}
    for n in range(1, steps + 1):  # noqa: B007 - n is the result
        throttle = KEEPER.throttle(env.privileged_state())  # slows for tight curves
        obs, r, term, trunc, info = env.step(p_controller(obs, env, throttle))
        total += r
        if term or trunc:
            break
    return total, n, term, trunc, info


def test_reward_at_cruise_speed() -> None:
    env = DrivingEnv("curvy_loop")
    obs, _ = env.reset(seed=0, options={"s": 5.0, "lateral": 0.0, "heading_offset": 0.0})
    obs, r, term, trunc, info = env.step(p_controller(obs, env))
    assert r == pytest.approx(10.0 / 9.0)  # paper eq. 11 at 10 m/s: ≈ 1.1
    assert not term and not trunc and info["on_road"]
    assert info["executed_action"][1] == pytest.approx(0.2)  # the offset alone
    assert info["throttle_offset"] == 0.2


def test_off_road_terminates_with_penalty() -> None:
    env = DrivingEnv("curvy_loop")
    env.reset(seed=0, options={"s": 5.0, "lateral": 1.0, "heading_offset": 0.3})
    for _ in range(50):
        _, r, term, _, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
        if term:
            break
    assert term and r == -100.0
    assert not info["on_road"] and not info["lap_completed"]


def test_controller_completes_a_lap_of_curvy_loop() -> None:
    env = DrivingEnv("curvy_loop")
    obs, _ = env.reset(seed=3)
    total, n, term, trunc, info = drive(env, obs, 3000)
    assert term and not trunc
    assert info["lap_completed"] and info["laps"] == 1
    assert info["progress"] >= env.road.length
    assert total == pytest.approx(n * 10.0 / 9.0, rel=0.02)
    assert n == pytest.approx(env.road.length / 1.0, rel=0.02)  # 1 m per step at 10 m/s


@pytest.mark.parametrize("name", ["s_bends", "hairpin", "urban_grid"])
def test_controller_finishes_other_roads(name: str) -> None:
    env = DrivingEnv(name)
    obs, _ = env.reset(seed=1)
    _, _, term, _, info = drive(env, obs, 3000)
    assert term and info["lap_completed"], info


def test_step_limit_truncates() -> None:
    env = DrivingEnv("curvy_loop", DrivingConfig(max_steps=10))
    obs, _ = env.reset(seed=0)
    _, n, term, trunc, _ = drive(env, obs, 100)
    assert trunc and not term and n == 10


def test_privileged_state() -> None:
    env = DrivingEnv("curvy_loop")
    obs, _ = env.reset(seed=5)
    obs, *_, info = env.step(p_controller(obs, env))
    st = env.privileged_state()
    assert isinstance(st, DrivingState)
    assert (st.x, st.y) == info["pose"]
    assert st.lateral == pytest.approx(float(obs[0]), abs=1e-5)
    assert st.heading_error == pytest.approx(float(obs[1]), abs=1e-5)
    assert st.speed == pytest.approx(float(obs[2]), abs=1e-5)
    assert st.road is env.road and st.vehicles.shape == (0, 4)
    assert st.dt == 0.1 and st.throttle_offset == 0.2 and st.cruise_speed == 10.0
    s, lat, _, _ = env.road.project(np.array([st.x]), np.array([st.y]), np.array([st.heading]))
    assert s[0] == pytest.approx(st.s, abs=1e-6) and lat[0] == pytest.approx(st.lateral, abs=1e-6)


def test_spawn_is_random_but_seeded() -> None:
    env = DrivingEnv("curvy_loop")
    poses = [env.reset(seed=s)[1]["pose"] for s in (1, 2, 1)]
    assert poses[0] == poses[2] and poses[0] != poses[1]


@pytest.mark.parametrize("env_id", IDS)
def test_check_env(env_id: str) -> None:
    env = gym.make(env_id)
    try:
        check_env(env.unwrapped, skip_render_check=True)
    finally:
        env.close()


@pytest.mark.parametrize("env_id", NO_TRAFFIC_IDS)
def test_two_envs_in_lockstep_are_identical(env_id: str) -> None:
    truth = DrivingConfig(obs="truth")  # the ids default to latent; truth keeps this fast
    a, b = gym.make(env_id, config=truth), gym.make(env_id, config=truth)
    oa, _ = a.reset(seed=42)
    ob, _ = b.reset(seed=42)
    a.action_space.seed(7)
    for _ in range(200):
        act = a.action_space.sample()
        oa, ra, ta, tra, _ = a.step(act)
        ob, rb, tb, trb, _ = b.step(act)
        np.testing.assert_array_equal(oa, ob)
        assert (ra, ta, tra) == (rb, tb, trb)
        if ta or tra:
            oa, _ = a.reset()
            ob, _ = b.reset()
            np.testing.assert_array_equal(oa, ob)


def test_make_with_config_override() -> None:
    cfg = DrivingConfig(throttle_offset=0.0, preview_distances=(10.0,), max_steps=50)
    env = gym.make("hfbench/CurvyLoop-v2", config=cfg)
    assert env.observation_space.shape == (4,)
    assert env.unwrapped.config is cfg and env.unwrapped.max_steps == 50


def test_unknown_observation_mode() -> None:
    with pytest.raises(ValueError, match=r"no_such_mode.*truth"):
        DrivingEnv("curvy_loop", DrivingConfig(obs="no_such_mode"))
