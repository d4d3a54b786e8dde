"""The paper's "ideal controller" for the inverted pendulum: LQR from the MuJoCo model itself.

The model is linearised at the upright equilibrium with ``mujoco.mjd_transitionFD`` (one
physics step, composed over the env's ``frame_skip``), the discrete Riccati equation is solved
with scipy, and the action is ``u = -K x`` clipped to the action range.

``PredictivePendulumLQR`` is the same controller for a person whose command reaches the
actuator through a reaction delay and a first-order lag (``hfbench.oracles.human_model
.pendulum_hand``): the LQR of the plant together with that delay and lag, on the state
extended by the commands still in the delay line and the lag's output. It is how a person
balances despite a delay (McRuer's operator adapts the loop's equalisation; the
intermittent predictive controller of Gawthrop et al. 2011 predicts over the delay).
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import mujoco
import numpy as np
from scipy.linalg import solve_discrete_are

from hfbench.scenarios.envs.unwrapped import box_action_space, mujoco_env

DEFAULT_STATE_COST = (1.0, 10.0, 1.0, 1.0)  # cart x [m], pole angle [rad], their rates
DEFAULT_ACTION_COST = 0.1


@dataclass(frozen=True)
class PendulumLQRConfig:
    """Weights of the LQR cost.

    Attributes:
        state_cost: Diagonal of Q for (cart position, pole angle, cart velocity, pole
            angular velocity), each > 0.
        action_cost: R for the actuator command (> 0).
    """

    state_cost: tuple[float, float, float, float] = DEFAULT_STATE_COST
    action_cost: float = DEFAULT_ACTION_COST


def linearise(env: gym.Env) -> tuple[np.ndarray, np.ndarray]:
    """Discrete-time linearisation of one env step at the upright equilibrium.

    Args:
        env: An ``InvertedPendulum`` env (any wrapper); its model and data are restored.

    Returns:
        ``(A, B)`` of shapes (4, 4) and (4, 1) for the state (qpos, qvel) over one env step
        (``frame_skip`` physics steps).
    """
    base = mujoco_env(env)
    model, frame_skip = base.model, base.frame_skip
    data = mujoco.MjData(model)
    data.qpos[:] = 0.0
    data.qvel[:] = 0.0
    data.ctrl[:] = 0.0
    n = 2 * model.nv + model.na
    a = np.zeros((n, n))
    b = np.zeros((n, model.nu))
    integrator = model.opt.integrator
    # mjd_transitionFD refuses the RK4 integrator: linearise with Euler, then restore.
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    try:
        mujoco.mjd_transitionFD(model, data, 1e-6, True, a, b, None, None)
    finally:
        model.opt.integrator = integrator
    a_step, b_step = np.eye(n), np.zeros_like(b)
    for _ in range(frame_skip):
        a_step, b_step = a @ a_step, a @ b_step + b
    return a_step, b_step


def lqr_gain(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Infinite-horizon discrete LQR gain ``K`` with ``u = -K x``.

    Args:
        a: State matrix, shape (n, n).
        b: Input matrix, shape (n, m).
        q: State cost, shape (n, n), positive semi-definite.
        r: Input cost, shape (m, m), positive definite.

    Returns:
        Gain of shape (m, n).
    """
    p = solve_discrete_are(a, b, q, r)
    return np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)


def delayed_plant(
    a: np.ndarray, b: np.ndarray, delay_steps: int, follow: float
) -> tuple[np.ndarray, np.ndarray]:
    """The plant with a delay line and a first-order lag in front of its single input.

    The extended state is ``(x, c_1 … c_d, h)``: the plant's state, the ``d`` commands in the
    delay line (oldest first) and the lag's output of the last step; per step the oldest
    command ``c_1`` (the new command ``u`` without a delay) moves the lag's output to
    ``h' = h + follow (c_1 - h)``, which drives the plant, and ``u`` joins the line.

    Args:
        a: Plant state matrix, shape (n, n).
        b: Plant input matrix, shape (n, 1).
        delay_steps: Length of the delay line [steps], >= 0.
        follow: Fraction of the gap the lag closes per step, in (0, 1] (1: no lag).

    Returns:
        ``(A, B)`` of shapes (n + d + 1, n + d + 1) and (n + d + 1, 1).
    """
    n, d = a.shape[0], delay_steps
    size = n + d + 1
    big_a, big_b = np.zeros((size, size)), np.zeros((size, 1))
    lag_out = n + d
    # What the lag moves towards: the oldest command in the line, or u itself without one.
    towards_a, towards_b = np.zeros(size), np.zeros(1)
    if d:
        towards_a[n] = 1.0
        for i in range(d - 1):
            big_a[n + i, n + i + 1] = 1.0
        big_b[n + d - 1, 0] = 1.0
    else:
        towards_b[0] = 1.0
    big_a[lag_out] = follow * towards_a
    big_a[lag_out, lag_out] += 1.0 - follow
    big_b[lag_out] = follow * towards_b
    big_a[:n, :n] = a
    big_a[:n] += b @ big_a[lag_out : lag_out + 1]
    big_b[:n] += b @ big_b[lag_out : lag_out + 1]
    return big_a, big_b


class PendulumLQR:
    """LQR oracle for ``InvertedPendulum``: reads the true state, returns the force command."""

    def __init__(self, env: gym.Env, config: PendulumLQRConfig | None = None) -> None:
        self.config = config or PendulumLQRConfig()
        a, b = linearise(env)
        q = np.diag(self.config.state_cost)
        r = np.array([[self.config.action_cost]])
        self.gain = lqr_gain(a, b, q, r)
        space = box_action_space(env)
        self.low, self.high = space.low.astype(np.float64), space.high.astype(np.float64)

    def act_on_state(self, state: np.ndarray) -> np.ndarray:
        """Action for a state (qpos, qvel), shape (4,) → (1,), clipped to the action range."""
        return np.clip(-self.gain @ np.asarray(state, dtype=np.float64), self.low, self.high)

    def __call__(self, env: gym.Env) -> np.ndarray:
        """Action for the env's current true state (its MuJoCo ``qpos`` and ``qvel``)."""
        data = mujoco_env(env).data
        return self.act_on_state(np.concatenate([data.qpos, data.qvel]))


class PredictivePendulumLQR:
    """LQR oracle for a person whose command reaches the pendulum delayed and lagged.

    Args:
        env: An ``InvertedPendulum`` env (any wrapper).
        delay_steps: The person's reaction delay [env steps], >= 0.
        follow: Fraction of the gap the person's lag closes per step, in (0, 1].
        config: LQR weights on the plant's state and the command (the extended state's
            delay line and lag output cost nothing).
    """

    def __init__(
        self,
        env: gym.Env,
        delay_steps: int,
        follow: float,
        config: PendulumLQRConfig | None = None,
    ) -> None:
        self.config = config or PendulumLQRConfig()
        a, b = delayed_plant(*linearise(env), delay_steps, follow)
        q = np.zeros_like(a)
        n = len(self.config.state_cost)
        q[:n, :n] = np.diag(self.config.state_cost)
        self.gain = lqr_gain(a, b, q, np.array([[self.config.action_cost]]))
        self.delay_steps = delay_steps
        space = box_action_space(env)
        self.low, self.high = space.low.astype(np.float64), space.high.astype(np.float64)

    def act(self, env: gym.Env, pending: tuple[float, ...], lag_output: float) -> np.ndarray:
        """Command, shape (1,), clipped to the action range, for the env's true state.

        Args:
            env: The pendulum env (its MuJoCo ``qpos`` and ``qvel`` are read).
            pending: The ``delay_steps`` commands in the delay line, oldest first.
            lag_output: The lag's output of the last step.
        """
        if len(pending) != self.delay_steps:
            raise ValueError(f"need {self.delay_steps} pending commands, got {len(pending)}")
        data = mujoco_env(env).data
        state = np.concatenate([data.qpos, data.qvel, pending, [lag_output]])
        return np.clip(-self.gain @ state, self.low, self.high)
