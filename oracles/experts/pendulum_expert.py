"""The pendulum's expert: the ideal LQR, or a person giving its command by hand.

``make_pendulum_expert`` gives the published ideal controller (``OracleExpert`` around
``PendulumLQR``, bit for bit) when the hand is ideal (``PendulumHandConfig()``, the
``expert`` level), and otherwise a ``PendulumHumanExpert``: the predictive LQR of the
plant with the person's own delay and lag (``PredictivePendulumLQR``), whose command goes
through the hand (``PendulumHand``: delay, corrections, lag, drift, noise), then the
encoding (as is, or snapped to the bins).
"""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np

from hfbench.oracles.controllers.pendulum_lqr import PendulumLQR, PredictivePendulumLQR
from hfbench.oracles.experts.expert import Expert, ExpertCommand, OracleExpert
from hfbench.oracles.human_model.pendulum_hand import PendulumHand, PendulumHandConfig
from hfbench.scenarios.envs.unwrapped import box_action_space, mujoco_env

Encode = Callable[[np.ndarray], np.ndarray]


class PendulumHumanExpert:
    """A person balancing the pendulum: predictive LQR → hand → encoding.

    Args:
        env: The pendulum env (any wrapper); its dt and action range set up the hand.
        config: The hand's constants.
        encode: Maps the hand's command, shape (1,), to the feedback given (a
            ``Quantizer``); None = as is.
    """

    def __init__(self, env: gym.Env, config: PendulumHandConfig, encode: Encode | None) -> None:
        space = box_action_space(env)
        self.hand = PendulumHand(
            config, mujoco_env(env).dt, float(space.low[0]), float(space.high[0])
        )
        self.controller = PredictivePendulumLQR(env, self.hand.delay_steps, self.hand.follow)
        self.encode = encode
        self.last_command: ExpertCommand | None = None

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode with the hand at rest; ``rng`` drives its noise and drift."""
        self.hand.reset(rng)

    def _advance(self, env: gym.Env) -> np.ndarray:
        """One env step of the person: the hand's command now, shape (1,)."""
        command = self.controller.act(env, self.hand.pending, self.hand.position)
        return np.array([self.hand(float(command[0]))])

    def observe(self, env: gym.Env) -> None:
        """A step on which the policy acts: the person keeps balancing in their head, so
        the delay line and the lag run in env time."""
        self._advance(env)

    def act(self, env: gym.Env) -> np.ndarray:
        """The hand's command, encoded; both kept in ``last_command``."""
        raw = self._advance(env)
        encoded = self.encode(raw) if self.encode is not None else raw
        self.last_command = ExpertCommand(raw.copy(), np.array(encoded, copy=True))
        return encoded


def make_pendulum_expert(
    env: gym.Env, config: PendulumHandConfig | None = None, encode: Encode | None = None
) -> Expert:
    """The pendulum's expert for a hand (None or ideal: the published LQR, bit for bit).

    Args:
        env: The pendulum env (any wrapper).
        config: The hand's constants (a level's ``[pendulum]`` table).
        encode: The feedback's encoding (a ``Quantizer``); None = as is.
    """
    if config is None or config.is_ideal:
        return OracleExpert(PendulumLQR(env), encode)
    return PendulumHumanExpert(env, config, encode)
