"""The concrete env under a Gymnasium env's wrappers, checked, for code that reads its truth.

Experts, the watch view and the human session read what only the concrete env has (the
driving env's ``privileged_state()`` and ``road``, the MuJoCo model and data of the pendulum);
``gym.Env.unwrapped`` promises a plain ``gym.Env``. These functions return the concrete env
and fail with a clear message when the env is another one.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, TypeVar

import gymnasium as gym
from gymnasium.spaces import Box

from hfbench.scenarios.envs.driving_env import DrivingEnv

if TYPE_CHECKING:
    from gymnasium.envs.mujoco.mujoco_env import MujocoEnv

T = TypeVar("T")


def driving_env(env: gym.Env) -> DrivingEnv:
    """The ``DrivingEnv`` under ``env``'s wrappers (``env`` itself when it is one).

    Raises:
        TypeError: ``env`` is not a driving env.
    """
    return _checked(env.unwrapped, DrivingEnv)


def mujoco_env(env: gym.Env) -> MujocoEnv:
    """The Gymnasium ``MujocoEnv`` under ``env``'s wrappers (its ``model``, ``data``).

    Raises:
        TypeError: ``env`` is not a MuJoCo env.
    """
    from gymnasium.envs.mujoco.mujoco_env import MujocoEnv  # imports mujoco: only when asked

    return _checked(env.unwrapped, MujocoEnv)


def box_action_space(env: gym.Env) -> Box:
    """``env``'s action space, a ``Box`` (every env of the suite has continuous actions).

    Raises:
        TypeError: The action space is not a ``Box``.
    """
    return _checked(env.action_space, Box)


def _checked(value: object, kind: type[T]) -> T:
    """``value``, if it is a ``kind``.

    Raises:
        TypeError: It is not.
    """
    if not isinstance(value, kind):
        raise TypeError(f"expected a {kind.__name__}, got {type(value).__name__}")
    return value
