"""libsumo coupling of highway_traffic: background vehicles, ego placement, collisions."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from hfbench.scenarios.envs.driving_env import DrivingConfig, DrivingEnv
from hfbench.scenarios.sumo.traffic import TrafficSim, TrafficSimBusy, collides


def keep_lane(obs: np.ndarray, env: DrivingEnv, throttle: float = 0.0) -> np.ndarray:
    delta = math.atan(env.car.wheelbase * obs[3]) - 0.3 * obs[0] - 1.0 * obs[1]
    return np.array([delta / env.car.max_steer, throttle], dtype=np.float32)


@pytest.fixture
def env():
    e = DrivingEnv("highway_traffic")
    yield e
    e.close()


def test_background_moves_and_ego_is_placed_in_sumo(env: DrivingEnv) -> None:
    obs, info = env.reset(seed=0)
    start = env.privileged_state().vehicles
    assert start.shape[1] == 4 and len(start) >= 10
    for _ in range(30):
        obs, _, term, _, info = env.step(keep_lane(obs, env))
        assert not term
        x, y = env.traffic.ego_position()
        assert (x, y) == pytest.approx(info["pose"], abs=0.05)
    end = env.privileged_state().vehicles
    moved = np.hypot(*(end[:, :2] - start[: len(end), :2]).T)
    assert np.median(moved) > 10.0  # ~3 s at 10-14 m/s
    assert (end[:, 3] > 0).all()
    import libsumo

    # SUMO knows the ego where the bicycle put it, moving at the bicycle's speed.
    assert libsumo.vehicle.getSpeed("ego") == pytest.approx(float(obs[2]), abs=0.2)


def test_a_second_traffic_sim_in_one_process_fails(env: DrivingEnv) -> None:
    """libsumo's rule; a second env gets a world of its own process (test_traffic_process)."""
    env.reset(seed=0)
    spec = env.scenario
    args = (spec.net_file(), spec.route_file(), spec.route, env.car.dt)
    with pytest.raises(TrafficSimBusy, match="one simulation per process"):
        TrafficSim(*args)
    env.close()
    TrafficSim(*args).close()  # free again once the first is closed


def test_traffic_is_reproducible(env: DrivingEnv) -> None:
    runs = []
    for _ in range(2):
        obs, _ = env.reset(seed=11)
        for _ in range(20):
            obs, *_ = env.step(keep_lane(obs, env))
        runs.append(env.privileged_state().vehicles)
    np.testing.assert_array_equal(runs[0], runs[1])
    env.reset(seed=12)
    assert not np.array_equal(env.privileged_state().vehicles[:, :2], runs[0][:, :2])


def test_full_throttle_ends_in_a_collision(env: DrivingEnv) -> None:
    obs, _ = env.reset(seed=2)
    for _ in range(3000):
        obs, r, term, trunc, info = env.step(keep_lane(obs, env, throttle=0.3))
        if term or trunc:
            break
    assert term and info["collision"] and r == -100.0


def test_traffic_can_be_switched_off() -> None:
    env = DrivingEnv("highway_traffic", DrivingConfig(traffic=False))
    env.reset(seed=0)
    assert env.traffic is None and env.privileged_state().vehicles.shape == (0, 4)


def test_collides_box_test() -> None:
    others = np.array([[4.0, 0.0, 0.0, 5.0], [0.0, 2.5, 0.0, 5.0]])
    assert collides(0.0, 0.0, 0.0, others[:1], 4.5, 1.8)
    assert not collides(0.0, 0.0, 0.0, others[1:], 4.5, 1.8)
    assert not collides(0.0, 0.0, 0.0, np.zeros((0, 4)), 4.5, 1.8)


def test_one_simulation_rule_is_a_user_error() -> None:
    from hfbench.scenarios.common.errors import UserError

    assert issubclass(TrafficSimBusy, UserError) and issubclass(TrafficSimBusy, RuntimeError)


def test_a_traffic_run_trains_and_evaluates_in_one_process(tmp_path, capsys) -> None:
    """Training and evaluation envs share the run's process: the first must free libsumo."""
    from hfbench.cli.entry import main

    argv = [
        "run",
        "--trainer",
        "sb3",
        "--scenario",
        "highway_traffic",
        "--obs",
        "truth",
        "--conditions",
        "sac",
        "--seeds",
        "1",
        "--steps",
        "150",
        "--eval-episodes",
        "1",
        "--workers",
        "1",
        "--quiet",
        "--out",
        str(tmp_path),
    ]
    assert main(argv) == 0, capsys.readouterr().err
    (run_file,) = (tmp_path / "runs").glob("*.json")
    assert len(json.loads(run_file.read_text())["eval_returns"]) == 1
