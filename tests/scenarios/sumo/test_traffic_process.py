"""SUMO worlds in processes of their own: the second traffic env of a process gets one, its
world equals the in-process one step for step, and no child outlives its env or its parent
(closed, garbage-collected, Ctrl-C, kill -9)."""

from __future__ import annotations

import gc
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hfbench.scenarios.envs.driving_env import DrivingConfig, DrivingEnv
from hfbench.scenarios.sumo.traffic import TrafficSim
from hfbench.scenarios.sumo.traffic_process import TrafficProcess, TrafficProcessError

TRUTH = DrivingConfig(obs="truth")
REPO = Path(__file__).parents[3]


def alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie counts as ended)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def gone_within(pid: int, seconds: float) -> bool:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if not alive(pid):
            return True
        time.sleep(0.05)
    return not alive(pid)


def rollout(env: DrivingEnv, seed: int, steps: int) -> list[np.ndarray]:
    """The background vehicles after every step of a straight, coasting drive."""
    env.reset(seed=seed)
    worlds = []
    for _ in range(steps):
        *_, terminated, truncated, _ = env.step(np.zeros(2, dtype=np.float32))
        worlds.append(env.privileged_state().vehicles.copy())
        if terminated or truncated:
            env.reset()
    return worlds


def test_the_second_traffic_env_runs_its_world_in_a_process_equal_to_the_first():
    first, second = DrivingEnv("highway_traffic", TRUTH), DrivingEnv("highway_traffic", TRUTH)
    try:
        here = rollout(first, 5, 60)
        there = rollout(second, 5, 60)
        assert isinstance(first.traffic, TrafficSim)
        assert isinstance(second.traffic, TrafficProcess)
        assert len(here[0]) >= 10
        for a, b in zip(here, there, strict=True):
            np.testing.assert_array_equal(a, b)  # bit for bit, not approximately
        state = second.privileged_state()  # SUMO knows the ego where the car put it
        assert second.traffic.ego_position() == pytest.approx((state.x, state.y), abs=0.05)
    finally:
        first.close()
        second.close()


@pytest.fixture
def holder():
    """A traffic env that holds this process's libsumo: the next env's world gets a child."""
    env = DrivingEnv("highway_traffic", TRUTH)
    env.reset(seed=0)
    yield env
    env.close()


def child_env(seed: int) -> DrivingEnv:
    env = DrivingEnv("highway_traffic", TRUTH)
    env.reset(seed=seed)
    assert isinstance(env.traffic, TrafficProcess)
    return env


def test_close_and_garbage_collection_end_the_child(holder):
    env = child_env(0)
    pid = env.traffic.pid
    assert pid is not None and alive(pid)
    env.close()
    assert not alive(pid)
    env.close()  # idempotent
    other = child_env(1)
    pid = other.traffic.pid
    del other
    gc.collect()
    assert gone_within(pid, 5.0)


def test_a_dead_child_is_one_error_naming_it(holder):
    env = child_env(0)
    os.kill(env.traffic.pid, signal.SIGKILL)
    with pytest.raises(TrafficProcessError, match="SUMO world's process ended"):
        env.step(np.zeros(2, dtype=np.float32))
    env.close()


# A parent with two traffic envs that prints its child's pid, then steps until stopped.
PARENT = """
import numpy as np
from hfbench.scenarios.envs.driving_env import DrivingConfig, DrivingEnv
envs = [DrivingEnv("highway_traffic", DrivingConfig(obs="truth")) for _ in range(2)]
for env in envs:
    env.reset(seed=0)
print(envs[1].traffic.pid, flush=True)
while True:
    for env in envs:
        *_, term, trunc, _ = env.step(np.zeros(2, dtype=np.float32))
        if term or trunc:
            env.reset()
"""


@pytest.mark.parametrize("stop", ["ctrl-c", "kill-9"])
def test_no_child_outlives_a_stopped_parent(stop):
    parent = subprocess.Popen(
        [sys.executable, "-c", PARENT],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own group: a terminal's Ctrl-C reaches the whole group
        cwd=REPO,
    )
    try:
        child = int(parent.stdout.readline())
        assert alive(child)
        time.sleep(0.5)  # stepping
        if stop == "ctrl-c":
            os.killpg(parent.pid, signal.SIGINT)
        else:
            os.killpg(parent.pid, signal.SIGKILL)
        parent.wait(30)
        assert gone_within(child, 5.0), f"the SUMO child {child} outlived its parent ({stop})"
        if stop == "ctrl-c":
            assert "KeyboardInterrupt" in parent.stderr.read()  # the parent's, not the child's
    finally:
        if parent.poll() is None:
            os.killpg(parent.pid, signal.SIGKILL)
            parent.wait()
