"""What the trainer needs of an expert: an action for the env's current true state."""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple, Protocol

import gymnasium as gym
import numpy as np


class ExpertCommand(NamedTuple):
    """What an expert gave on its last ``act``: before and after the feedback encoding.

    Both have the action's shape ``(action_dim,)``. ``raw`` is the expert's own output before
    quantisation (for driving, dimension 0 is the channel's output: the wheel command in
    [-1, 1] for steer, the head yaw [rad] for head); ``encoded`` is what the env received.
    """

    raw: np.ndarray
    encoded: np.ndarray


class Expert(Protocol):
    """A simulated human or ideal controller giving feedback as actions.

    An expert reads the privileged (true) state of the env, never its observation.
    """

    def reset(self, rng: np.random.Generator) -> None:
        """Start a new episode (clear delays and filters); ``rng`` drives any noise."""

    def observe(self, env: gym.Env) -> None:
        """A step of the feedback window on which the policy acts: the expert watches."""

    def act(self, env: gym.Env) -> np.ndarray:
        """The feedback action for the env's current state, in the env's action space."""


class OracleExpert:
    """An oracle whose action is passed through an encoding (identity or a quantizer).

    Args:
        oracle: Maps the env to an action (reads the true state).
        encode: Maps that action to the feedback given, e.g. a ``Quantizer``; None = as is.
    """

    def __init__(
        self,
        oracle: Callable[[gym.Env], np.ndarray],
        encode: Callable[[np.ndarray], np.ndarray] | None = None,
    ) -> None:
        self.oracle = oracle
        self.encode = encode
        self.last_command: ExpertCommand | None = None

    def reset(self, rng: np.random.Generator) -> None:
        """Stateless: nothing to clear."""

    def observe(self, env: gym.Env) -> None:
        """Stateless: nothing to track."""

    def act(self, env: gym.Env) -> np.ndarray:
        """Oracle action, encoded; both kept in ``last_command``."""
        action = self.oracle(env)
        encoded = self.encode(action) if self.encode is not None else action
        self.last_command = ExpertCommand(np.array(action, copy=True), np.array(encoded, copy=True))
        return encoded
