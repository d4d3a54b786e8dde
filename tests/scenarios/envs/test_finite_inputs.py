"""Finite inputs only: non-finite or wrong-shaped actions and reset options raise at once."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from hfbench.scenarios.envs.driving_env import END_MARGIN, DrivingConfig, DrivingEnv


@pytest.fixture(scope="module")
def env() -> DrivingEnv:
    return DrivingEnv("curvy_loop", DrivingConfig(obs="truth"))


def _outcome_within(seconds: float, call) -> BaseException | None:
    """Run ``call`` in a daemon thread; fail unless it ends within ``seconds``."""
    box: list = []

    def target() -> None:
        try:
            call()
            box.append(None)
        except BaseException as error:  # handed to the test
            box.append(error)

    worker = threading.Thread(target=target, daemon=True)
    worker.start()
    worker.join(seconds)
    assert not worker.is_alive(), f"still running after {seconds} s"
    return box[0]


def test_nan_steer_raises_within_a_second(env: DrivingEnv) -> None:
    env.reset(seed=0)
    error = _outcome_within(1.0, lambda: env.step(np.array([math.nan, 0.5], dtype=np.float32)))
    assert isinstance(error, ValueError) and "finite" in str(error)


@pytest.mark.parametrize("action", [[0.0, math.nan], [math.inf, 0.0], [0.1, -math.inf]])
def test_non_finite_action_raises(env: DrivingEnv, action: list[float]) -> None:
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(action)


@pytest.mark.parametrize(
    "action",
    [np.zeros(3), np.zeros(1), np.zeros((2, 1)), np.zeros((1, 2)), 0.5, [0.1, 0.2, 0.3]],
    ids=["(3,)", "(1,)", "(2,1)", "(1,2)", "scalar", "list of 3"],
)
def test_wrong_shaped_action_raises(env: DrivingEnv, action) -> None:
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        env.step(action)


@pytest.mark.parametrize("key", ["s", "lateral", "heading_offset", "speed"])
@pytest.mark.parametrize("value", [math.nan, math.inf, "fast"])
def test_non_finite_reset_option_raises(env: DrivingEnv, key: str, value) -> None:
    error = _outcome_within(1.0, lambda: env.reset(seed=0, options={key: value}))
    assert isinstance(error, ValueError) and key in str(error)


def test_negative_speed_option_raises(env: DrivingEnv) -> None:
    with pytest.raises(ValueError, match="speed"):
        env.reset(seed=0, options={"speed": -1.0})


def test_open_road_spawn_beyond_the_end_is_refused() -> None:
    env = DrivingEnv("s_bends", DrivingConfig(obs="truth"))
    length = env.road.length
    for s in (length + 10.0, length, length - 0.5 * END_MARGIN, -1.0):
        with pytest.raises(ValueError, match="reset option s"):
            env.reset(seed=0, options={"s": s})
    env.reset(seed=0, options={"s": length - 2.0 * END_MARGIN})  # just before the end: fine


def test_closed_road_spawn_wraps(env: DrivingEnv) -> None:
    env.reset(seed=0, options={"s": env.road.length + 5.0})
    assert env.privileged_state().s == pytest.approx(5.0, abs=0.1)


def test_road_locate_refuses_nan(env: DrivingEnv) -> None:
    road = env.road
    for hint in (-1, 3):
        error = _outcome_within(1.0, lambda h=hint: road.locate(math.nan, 0.0, h))
        assert isinstance(error, ValueError)
    with pytest.raises(ValueError):
        road.locate(0.0, math.inf, 0)


def test_finite_actions_still_step(env: DrivingEnv) -> None:
    env.reset(seed=0)
    for action in ([0.0, 0.0], (0.1, 0.2), np.array([-2.0, 3.0], dtype=np.float32)):
        obs, reward, *_ = env.step(action)
        assert np.isfinite(obs).all() and math.isfinite(reward)
