"""The simulated human's hand on the pendulum's actuator: the force command, as a person gives it.

The pendulum's expert is an LQR (``hfbench.oracles.controllers.pendulum_lqr``); a person in
its place gives that command through a hand that carries the human-operator imperfections
of the driving channels (``channels.py``; ``docs/design-notes.md``, "Simulated humans as
imperfect as people"). Per env step (0.04 s on ``InvertedPendulum-v5``) the command goes
through

* a reaction delay (a FIFO of ``round(delay / dt)`` steps);
* intermittent corrections: a new target every ``round(hold / dt)`` steps, held between;
* a neuromuscular first-order lag towards the target;
* a slow drift (an Ornstein-Uhlenbeck bias, new each episode);
* signal-dependent motor noise (a floor plus a part proportional to |command|);
* the clip to the action range.

Every stage is off at its default, so ``PendulumHandConfig()`` is the published ideal
controller. An episode starts with the hand at rest (the commands in flight and the
hand's position 0: the pendulum starts at rest, upright). The commands still in the delay
line (``pending``) and the noiseless hand position (``position``) are what a person knows of
their own action (an efference copy): the expert's predictive LQR reads them. All noise
comes from the ``np.random.Generator`` given to ``reset``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from hfbench.oracles.human_model.channels import OUDrift, motor_noise_std
from hfbench.scenarios.common.scalar import clamp


@dataclass(frozen=True)
class PendulumHandConfig:
    """The hand on the pendulum's actuator; the defaults are the ideal controller.

    Attributes:
        delay: Reaction delay [s], ≥ 0, rounded to whole steps of the env's dt.
        lag: Time constant of the neuromuscular first-order lag [s], ≥ 0 (0: none).
        hold: Interval between corrections [s], ≥ 0: a new target every
            ``round(hold / dt)`` steps, held in between (0 or one step: every step).
        noise_std: Floor of the motor noise's std, in the action's units (the force
            command of range [-3, 3]), ≥ 0.
        noise_gain: Signal-dependent motor noise [-], ≥ 0: the std grows by this much per
            unit of |command| (Harris & Wolpert 1998); floor and part add as variances.
        drift_std: Stationary std of a slow drift of the command, in the action's units, ≥ 0.
        drift_time: Correlation time of the drift [s], > 0.
    """

    delay: float = 0.0
    lag: float = 0.0
    hold: float = 0.0
    noise_std: float = 0.0
    noise_gain: float = 0.0
    drift_std: float = 0.0
    drift_time: float = 5.0

    def __post_init__(self) -> None:
        if min(self.delay, self.lag, self.hold, self.noise_std) < 0.0:
            raise ValueError("need delay, lag, hold and noise_std >= 0")
        if min(self.noise_gain, self.drift_std) < 0.0:
            raise ValueError("need noise_gain and drift_std >= 0")
        if not self.drift_time > 0.0:
            raise ValueError("need drift_time > 0")

    @property
    def is_ideal(self) -> bool:
        """True when every stage is off: the published ideal controller."""
        return self == PendulumHandConfig()


def lag_follow(lag: float, dt: float) -> float:
    """Fraction of the gap to its target the lag closes per step, in (0, 1]: ``1 - exp(-dt /
    lag)`` (exact for a target held over the step), 1 without a lag (``lag`` 0)."""
    return 1.0 if lag == 0.0 else 1.0 - math.exp(-dt / lag)


class PendulumHand:
    """The person's hand: delay, intermittent corrections, lag, drift and noise, clipped.

    Args:
        config: The hand's constants.
        dt: Step of the env [s], > 0.
        low: Lower end of the action range.
        high: Upper end of the action range, > low.
    """

    def __init__(self, config: PendulumHandConfig, dt: float, low: float, high: float) -> None:
        self.config = config
        self.dt = float(dt)
        self.low, self.high = float(low), float(high)
        self.delay_steps = round(config.delay / self.dt)
        """Length of the delay line [steps]."""
        self.hold_steps = max(1, round(config.hold / self.dt))
        """Steps between two corrections [steps]."""
        self.follow = lag_follow(config.lag, self.dt)
        """Fraction of the gap to the target the lag closes per step."""
        self._drift = OUDrift(config.drift_std, config.drift_time, self.dt)
        self._fifo: deque[float] = deque()
        self._position = self._target = 0.0
        self._since = 0
        self._rng = np.random.default_rng(0)
        self.reset(self._rng)

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode with the hand at rest; ``rng`` drives the noise and the drift."""
        self._fifo.clear()
        self._fifo.extend([0.0] * self.delay_steps)
        self._position = self._target = 0.0
        self._since = 0
        self._drift.reset()
        self._rng = rng

    @property
    def pending(self) -> tuple[float, ...]:
        """The commands in the delay line, oldest first (``delay_steps`` of them)."""
        return tuple(self._fifo)

    @property
    def position(self) -> float:
        """The hand's noiseless output of the last step (0 at an episode start)."""
        return self._position

    def __call__(self, command: float) -> float:
        """Feed the controller's command; returns the hand's, clipped to the action range."""
        config = self.config
        self._fifo.append(float(command))
        out = self._fifo.popleft()
        if self._since % self.hold_steps == 0:
            self._target = out
        self._since += 1
        self._position += self.follow * (self._target - self._position)
        out = self._position
        if config.drift_std > 0.0:
            out += self._drift(self._rng)
        if config.noise_std > 0.0 or config.noise_gain > 0.0:
            std = motor_noise_std(config.noise_std, config.noise_gain, out)
            out += std * float(self._rng.standard_normal())
        return clamp(out, self.low, self.high)
