"""The MuJoCo inverted-pendulum track: Gymnasium's ``InvertedPendulum-v5``, reused as is.

The paper (section 6) used ``InvertedPendulum-v2``; v5 is the same task on the maintained
MuJoCo bindings: observation (4,) = (cart position [m], pole angle [rad], cart velocity [m/s],
pole angular velocity [rad/s]), action Box(-3, 3, (1,)) [N, scaled], reward 1 per step while
the pole is up, 1000 steps at most.
"""

from __future__ import annotations

import os

import gymnasium as gym

PENDULUM_ENV_ID = "InvertedPendulum-v5"
PENDULUM_MAX_STEPS = 1000


def make_pendulum_env(
    max_episode_steps: int = PENDULUM_MAX_STEPS, render_mode: str | None = None
) -> gym.Env:
    """Make the pendulum environment.

    Args:
        max_episode_steps: Truncation limit [steps], 1..1000.
        render_mode: Gymnasium's MuJoCo rendering: ``None``, ``"rgb_array"`` or ``"human"``.
            Without a display, off-screen frames need ``MUJOCO_GL=egl`` (set here unless
            the caller chose a backend).

    Returns:
        The Gymnasium environment (with the standard wrappers ``gym.make`` adds).
    """
    if render_mode is not None and not os.environ.get("DISPLAY"):
        os.environ.setdefault("MUJOCO_GL", "egl")  # glfw, the default, needs a display
    return gym.make(PENDULUM_ENV_ID, max_episode_steps=max_episode_steps, render_mode=render_mode)
