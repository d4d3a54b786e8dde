"""Simulated-human feedback channels: a steering wheel and a head-direction tracker.

Paper, Sec. 4 and 5.1: the human steered with a wheel (Drive Force) or gave the head
direction through a Wii remote. Both are modelled as signal chains between an oracle,
which knows the road, and the feedback that reaches the trainer:

* ``SteerChannel`` — the wheel: the oracle's command reaches the wheel after a reaction
  delay (a FIFO of ``round(delay / dt)`` steps), plus small Gaussian motor noise.
* ``HeadChannel`` — the head: the head yaw follows the gaze angle (where the driver
  looks, the oracle's look-ahead point) through a first-order lag, the tracker measures
  it with noise and smooths it with a ``filterpy`` Kalman filter (a constant-rate model,
  as a head tracker would), and a fixed gain turns yaw into a steering command. The
  fixed gain is only right at one look-ahead distance, and the lag and noise come on top:
  an imperfect but usable driver, worse than the wheel, as in the paper (Table 2).

Both start an episode "already driving": the first input after ``reset`` fills the delay
line / sets the head yaw, since the car spawns on the road at speed. All noise comes
from the ``np.random.Generator`` given to ``reset``. The encodings (``encodings.py``)
turn the outputs into continuous or discrete feedback.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from hfbench.scenarios.common.scalar import clamp

_MIN_MEASUREMENT_VAR = 1e-10  # [rad²] keeps the filter well posed with the noise off
_INITIAL_RATE_VAR = 1.0  # [(rad/s)²] prior on the head's yaw rate at an episode start


@dataclass(frozen=True)
class SteerChannelConfig:
    """The steering wheel.

    Attributes:
        delay: Reaction delay [s], ≥ 0, rounded to whole steps of the env's dt.
        noise_std: Standard deviation of the motor noise on the command [-], ≥ 0
            (in steering-command units, 1 = full lock).
        gain: The wheel's command per unit of the oracle's command [-] (1: steers as
            much as the oracle; a fitted person may steer less or more).
        bias: Constant offset added to the command [-] (a person's steering bias).
    """

    delay: float = 0.2
    noise_std: float = 0.01
    gain: float = 1.0
    bias: float = 0.0

    def __post_init__(self) -> None:
        if self.delay < 0.0 or self.noise_std < 0.0:
            raise ValueError("need delay >= 0 and noise_std >= 0")


class SteerChannel:
    """A wheel: the oracle's steering command, delayed and slightly noisy.

    Args:
        config: Channel constants.
        dt: Step of the env [s], > 0.
    """

    def __init__(self, config: SteerChannelConfig | None = None, dt: float = 0.1) -> None:
        self.config = config if config is not None else SteerChannelConfig()
        self.dt = float(dt)
        self.delay_steps = round(self.config.delay / self.dt)
        """Length of the delay line [steps]."""
        self._fifo: deque[float] = deque()
        self._rng = np.random.default_rng(0)

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode: empty the delay line; ``rng`` drives the motor noise."""
        self._fifo.clear()
        self._rng = rng

    def __call__(self, steer_command: float) -> float:
        """Feed the oracle's command [-1, 1]; returns the wheel's command, clipped to [-1, 1]."""
        command = float(steer_command)
        if not self._fifo:
            self._fifo.extend([command] * self.delay_steps)
        self._fifo.append(command)
        out = self._fifo.popleft()
        if self.config.gain != 1.0 or self.config.bias != 0.0:
            out = self.config.gain * out + self.config.bias
        if self.config.noise_std > 0.0:
            out += self.config.noise_std * float(self._rng.standard_normal())
        return clamp(out, -1.0, 1.0)


@dataclass(frozen=True)
class HeadChannelConfig:
    """The head-direction channel.

    Attributes:
        time_constant: Time constant of the head's first-order lag behind the gaze [s], > 0.
        measurement_noise: Standard deviation of the tracker's yaw reading [rad], ≥ 0
            (about 1° by default: head jitter more than sensor noise).
        gain: Steering command per radian of head yaw [1/rad]; the default,
            ``2 * wheelbase / (look-ahead * max_steer)`` = 2 * 2.7 / (6 * 0.6) for the 6 m
            look-ahead of pure pursuit at the 10 m/s cruise speed, is pure pursuit's
            small-angle gain there.
        process_noise: Standard deviation of the yaw acceleration the Kalman filter's
            constant-rate model allows [rad/s²], > 0: lower smooths more and lags more.
    """

    time_constant: float = 0.3
    measurement_noise: float = 0.02
    gain: float = 1.5
    process_noise: float = 2.0

    def __post_init__(self) -> None:
        if self.time_constant <= 0.0 or self.measurement_noise < 0.0:
            raise ValueError("need time_constant > 0 and measurement_noise >= 0")
        if self.process_noise <= 0.0:
            raise ValueError("need process_noise > 0")


class HeadChannel:
    """Head yaw, lagging the gaze and tracked with noise, turned into a steering command.

    Args:
        config: Channel constants.
        dt: Step of the env [s], > 0.
    """

    def __init__(self, config: HeadChannelConfig | None = None, dt: float = 0.1) -> None:
        self.config = config if config is not None else HeadChannelConfig()
        self.dt = float(dt)
        # Exact discretisation of dh/dt = (gaze - h) / τ for a gaze held over one step.
        self._decay = math.exp(-self.dt / self.config.time_constant)
        self._r = max(self.config.measurement_noise**2, _MIN_MEASUREMENT_VAR)
        # filterpy imports SciPy: only where a head channel is built (not for a CLI's help).
        from filterpy.common import Q_discrete_white_noise
        from filterpy.kalman import KalmanFilter

        kf = KalmanFilter(dim_x=2, dim_z=1)
        kf.F = np.array([[1.0, self.dt], [0.0, 1.0]])
        kf.H = np.array([[1.0, 0.0]])
        kf.R = np.array([[self._r]])
        kf.Q = Q_discrete_white_noise(dim=2, dt=self.dt, var=self.config.process_noise**2)
        self.filter = kf
        """The tracker's ``filterpy`` Kalman filter on (yaw [rad], yaw rate [rad/s])."""
        self._yaw: float | None = None
        self._rng = np.random.default_rng(0)

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode: the next gaze sets the head yaw; ``rng`` drives the noise."""
        self._yaw = None
        self._rng = rng

    def __call__(self, gaze_yaw: float) -> float:
        """Feed the gaze angle [rad] (from the heading to where the driver looks, positive
        left); returns the steering command in [-1, 1] (continuous; encode it)."""
        gaze = float(gaze_yaw)
        kf = self.filter
        if self._yaw is None:
            self._yaw = gaze
            kf.x = np.array([[gaze], [0.0]])
            kf.P = np.diag([self._r, _INITIAL_RATE_VAR])
        else:
            self._yaw = self._decay * self._yaw + (1.0 - self._decay) * gaze
            kf.predict()
        z = self._yaw
        if self.config.measurement_noise > 0.0:
            z += self.config.measurement_noise * float(self._rng.standard_normal())
        kf.update(np.array([[z]]))
        return clamp(self.config.gain * float(kf.x[0, 0]), -1.0, 1.0)
