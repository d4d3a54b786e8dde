"""The pendulum's ideal controller: an LQR from the MuJoCo model keeps the pole up."""

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

from hfbench.oracles.controllers.pendulum_lqr import PendulumLQR, linearise, lqr_gain
from hfbench.oracles.human_model.quantizer import Quantizer
from hfbench.scenarios.envs.pendulum import PENDULUM_MAX_STEPS, make_pendulum_env


@pytest.fixture(scope="module")
def env():
    environment = make_pendulum_env()
    yield environment
    environment.close()


def test_linearisation_is_unstable_open_loop_and_stable_closed_loop(env):
    a, b = linearise(env)
    assert a.shape == (4, 4) and b.shape == (4, 1)
    assert max(abs(np.linalg.eigvals(a))) > 1.0  # an inverted pendulum falls by itself
    k = PendulumLQR(env).gain
    assert max(abs(np.linalg.eigvals(a - b @ k))) < 1.0


def test_gain_matches_riccati_solution():
    a = np.array([[1.0, 0.1], [0.0, 1.0]])
    b = np.array([[0.0], [0.1]])
    q, r = np.eye(2), np.array([[0.5]])
    p = solve_discrete_are(a, b, q, r)
    expected = np.linalg.inv(r + b.T @ p @ b) @ b.T @ p @ a
    assert lqr_gain(a, b, q, r) == pytest.approx(expected, rel=1e-12)


def test_action_is_clipped_to_range(env):
    oracle = PendulumLQR(env)
    # A pole leaning to +x is caught by pushing the cart to +x, at full force when far off.
    assert oracle.act_on_state(np.array([0.0, 1.0, 0.0, 0.0]))[0] == pytest.approx(3.0)
    assert oracle.act_on_state(np.array([0.0, -1.0, 0.0, 0.0]))[0] == pytest.approx(-3.0)
    small = oracle.act_on_state(np.array([0.0, 0.01, 0.0, 0.0]))[0]
    assert 0.0 < small < 3.0


@pytest.mark.parametrize("discrete", [False, True], ids=["continuous", "discrete"])
def test_keeps_pole_up_for_1000_steps_from_100_resets(env, discrete):
    oracle = PendulumLQR(env)
    quantizer = Quantizer(-3.0, 3.0, 50)
    for seed in range(100):
        env.reset(seed=seed)
        for step in range(PENDULUM_MAX_STEPS):
            action = oracle(env)
            if discrete:
                action = quantizer(action)
            _, _, terminated, truncated, _ = env.step(action.astype(np.float32))
            assert not terminated, f"pole fell at step {step} from the reset of seed {seed}"
            if truncated:
                break
        assert step == PENDULUM_MAX_STEPS - 1
