"""Environment speed in truth mode: ``python -m hfbench.scenarios.measure_speed``.

Steps a lane-keeping controller (curvature feed-forward + lateral/heading feedback,
reading only the truth observation) on one core, resets included, and prints
env steps per second for each scenario: raw ``DrivingEnv`` and through ``gymnasium.make``.
"""

from __future__ import annotations

import argparse
import math
import time

import gymnasium as gym
import numpy as np

from hfbench.scenarios.driving_env import DrivingEnv
from hfbench.scenarios.driving_registration import DRIVING_ENV_IDS, register_driving_envs


def steps_per_second(env: gym.Env, steps: int, seed: int = 0) -> float:
    """Env steps per second [1/s] over ``steps`` steps of a lane-keeping controller."""
    base: DrivingEnv = env.unwrapped
    wheelbase, max_steer = base.car.wheelbase, base.car.max_steer
    obs, _ = env.reset(seed=seed)
    action = np.zeros(2, dtype=np.float32)
    start = time.perf_counter()
    for _ in range(steps):
        delta = math.atan(wheelbase * obs[3]) - 0.3 * obs[0] - 1.0 * obs[1]
        action[0] = delta / max_steer
        obs, _, term, trunc, _ = env.step(action)
        if term or trunc:
            obs, _ = env.reset()
    return steps / (time.perf_counter() - start)


def main(argv: list[str] | None = None) -> None:
    """Print steps/s per scenario."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000)
    args = parser.parse_args(argv)
    register_driving_envs()
    for name, env_id in DRIVING_ENV_IDS.items():
        raw = DrivingEnv(name)
        fast = steps_per_second(raw, args.steps)
        raw.close()
        made = gym.make(env_id)
        wrapped = steps_per_second(made, args.steps)
        made.close()
        print(f"{name:16s} raw {fast:9,.0f} steps/s   gymnasium.make {wrapped:9,.0f} steps/s")


if __name__ == "__main__":
    main()
