"""The deterministic policy's evaluation episodes, for both trainers: returns (SB3's
``evaluate_policy``, unchanged), and per episode its length, whether it completed its lap and
its mean |lateral offset| (docs/design-notes.md, Measures that resolve)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor

from hfbench.protocol.builders import make_env
from hfbench.protocol.config import RunConfig
from hfbench.protocol.seeds import eval_seed


@dataclass(frozen=True)
class Evaluation:
    """What the evaluation episodes of one run gave, one item per episode in order.

    Attributes:
        returns: Undiscounted returns.
        lengths: Lengths [env steps], >= 1.
        successes: Whether the episode reached its goal (``info["lap_completed"]``).
        mean_abs_lateral: Mean |lateral offset| from the lane centre over the episode's steps
            [m], or None where the env has no lateral offset (the pendulum).
    """

    returns: list[float] = field(default_factory=list)
    lengths: list[int] = field(default_factory=list)
    successes: list[bool] = field(default_factory=list)
    mean_abs_lateral: list[float] | None = None


def lateral_of(env: gym.Env, info: dict[str, Any]) -> float | None:
    """The car's lateral offset after a step [m, positive left]: ``info["lateral"]``, else the
    driving env's ``privileged_state().lateral``; None for an env without one."""
    if "lateral" in info:
        return float(info["lateral"])
    state = getattr(env.unwrapped, "privileged_state", None)
    return float(state().lateral) if callable(state) else None


class EvalProbe(gym.Wrapper):
    """Passes every call through and keeps, per finished episode, its length, lap completion
    and mean |lateral offset| (read before a vectorised env resets it)."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.lengths: list[int] = []
        self.successes: list[bool] = []
        self.abs_lateral: list[float | None] = []
        self._length = 0
        self._lateral_sum: float | None = 0.0

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        """Reset the env and the episode's sums."""
        self._length, self._lateral_sum = 0, 0.0
        return self.env.reset(**kwargs)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """Step the env, add to the episode's sums, close the episode where it ends."""
        observation, reward, terminated, truncated, info = self.env.step(action)
        self._length += 1
        lateral = lateral_of(self.env, info)
        if lateral is None or self._lateral_sum is None:
            self._lateral_sum = None
        else:
            self._lateral_sum += abs(lateral)
        if terminated or truncated:
            self.lengths.append(self._length)
            self.successes.append(bool(info.get("lap_completed", False)))
            mean = None if self._lateral_sum is None else self._lateral_sum / self._length
            self.abs_lateral.append(mean)
        return observation, reward, terminated, truncated, info


def evaluate(model: BaseAlgorithm, config: RunConfig) -> Evaluation:
    """``config.eval_episodes`` episodes of the deterministic policy on a fresh env.

    The env is reset with ``eval_seed(config.seed)`` and each later episode continues its
    generator, so the returns are those SB3's ``evaluate_policy`` gives (and ``hfbench watch``
    replays).

    Args:
        model: The trained model (its training env, if any, is closed first: libsumo holds one
            simulation per process).
        config: The run.

    Returns:
        The episodes' :class:`Evaluation` (empty for ``eval_episodes == 0``).
    """
    if config.eval_episodes == 0:
        return Evaluation()
    training_env = model.get_env()
    if training_env is not None:
        # libsumo holds one simulation per process: the training env's SUMO must go first.
        training_env.close()
    probe = EvalProbe(make_env(config))
    env = Monitor(probe)
    env.reset(seed=eval_seed(config.seed))
    returns, lengths = evaluate_policy(
        model,
        env,
        n_eval_episodes=config.eval_episodes,
        deterministic=True,
        return_episode_rewards=True,
    )
    env.close()
    assert isinstance(returns, list)  # one return per episode (return_episode_rewards)
    n = len(returns)
    lateral = [float(v) for v in probe.abs_lateral[:n] if v is not None]
    return Evaluation(
        returns=[float(r) for r in returns],
        lengths=[int(x) for x in np.asarray(lengths).ravel()],
        successes=probe.successes[:n],
        mean_abs_lateral=lateral if len(lateral) == n else None,
    )
