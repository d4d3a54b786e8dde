"""Env steps per second of a driving env under its LQR steering expert: the one stepping
loop behind ``hfbench perf``'s env figures (``studies.perf``) and the traffic-worker figure
(``studies.traffic_step_timing``)."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from hfbench.scenarios.envs.driving_env import DrivingEnv

WARMUP_STEPS = 20


def expert_driven_steps_per_second(env: DrivingEnv, seconds: float) -> float:
    """Env steps/s of ``env`` driven by the LQR steering expert (seed 0), resets included.

    Only ``env.step`` and ``env.reset`` inside the loop are timed, not the expert, until
    ``seconds`` of that env time have passed, after ``WARMUP_STEPS`` untimed steps. The
    caller owns ``env`` (and closes it).

    Args:
        env: A driving env (SUMO's or highway-env's adapter), not yet reset.
        seconds: Env time to measure [s], > 0.

    Returns:
        Env steps per second of env time [1/s], > 0.
    """
    from hfbench.oracles.experts.driving_expert import make_driving_expert

    expert = make_driving_expert("steer", "continuous", "lqr")
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    expert.reset(rng)
    steps, spent = -WARMUP_STEPS, 0.0
    while spent < seconds:
        action = expert.act(env)
        start = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
            expert.reset(rng)
        if steps >= 0:
            spent += time.perf_counter() - start
        steps += 1
    return steps / spent
