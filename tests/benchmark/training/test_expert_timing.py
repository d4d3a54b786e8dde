"""The simulated human watches every step of the feedback window: the wheel's reaction delay
is counted in env time, also when the expert acts only on every other step."""

import numpy as np
import pytest

from hfbench.oracles.controllers.pure_pursuit import PurePursuit
from hfbench.oracles.experts.driving_expert import DrivingExpert, make_steer_oracle
from hfbench.oracles.human_model.channels import SteerChannelConfig
from hfbench.oracles.human_model.quantizer import Quantizer
from hfbench.scenarios.envs.driving_env import DrivingConfig, DrivingEnv


def test_delay_is_in_env_steps_when_the_expert_acts_on_alternate_steps():
    env = DrivingEnv("curvy_loop", DrivingConfig(obs="truth"))
    oracle = make_steer_oracle("lqr")
    expert = DrivingExpert(
        "steer",
        "continuous",
        oracle,
        PurePursuit(),
        Quantizer(),
        steer_config=SteerChannelConfig(delay=0.2, noise_std=0.0),
    )
    env.reset(seed=4)
    expert.reset(np.random.default_rng(0))
    rng = np.random.default_rng(1)
    oracle_steer, executed = [], {}
    for t in range(60):
        oracle_steer.append(oracle.steer(env.privileged_state()))
        if t % 2 == 0:
            action = expert.act(env)
            executed[t] = float(action[0])
        else:
            expert.observe(env)
            action = np.array([rng.uniform(-0.2, 0.2), 0.0], dtype=np.float32)
        env.step(action)
    for t, steer in executed.items():
        if t >= 2:  # 0.2 s = 2 env steps, not 2 expert calls (4 steps)
            assert steer == pytest.approx(
                np.clip(oracle_steer[t - 2], -1, 1), abs=1e-6
            )  # float32 action
