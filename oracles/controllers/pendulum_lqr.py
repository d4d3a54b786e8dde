"""The paper's "ideal controller" for the inverted pendulum: LQR from the MuJoCo model itself.

The model is linearised at the upright equilibrium with ``mujoco.mjd_transitionFD`` (one
physics step, composed over the env's ``frame_skip``), the discrete Riccati equation is solved
with scipy, and the action is ``u = -K x`` clipped to the action range.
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
