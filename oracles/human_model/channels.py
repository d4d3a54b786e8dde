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

Both can be made as imperfect as people (``docs/design-notes.md``, "Simulated humans as
imperfect as people"): the wheel with a neuromuscular lag, intermittent corrections,
signal-dependent motor noise and a slow drift, the head with a reaction delay,
signal-dependent jitter, a drift and a far gaze. Every such stage is off at its default,
so the defaults are the simulated human of the published runs; the shipped quality levels
(``levels.py``) switch them on.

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
# [s] the gaze's default look-ahead time: pure pursuit's (``controllers.pure_pursuit``).
GAZE_TIME = 0.3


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
        lag: Time constant of the neuromuscular first-order lag between the delayed
            command and the wheel [s], ≥ 0 (0: none; McRuer's crossover model, about 0.1).
        hold: Interval between a person's discrete corrections [s], ≥ 0: the wheel takes a
            new target every ``round(hold / dt)`` steps and holds it in between (0 or one
            step: every step; intermittent control).
        noise_gain: Signal-dependent motor noise [-], ≥ 0: the noise std grows by this
            much per unit of |command| (Harris & Wolpert 1998), on top of the floor
            ``noise_std``; the two add as independent variances.
        drift_std: Stationary std of a slow drift of the command [-], ≥ 0 (an
            Ornstein-Uhlenbeck bias, new each episode; 0: none).
        drift_time: Correlation time of the drift [s], > 0.
        lead: Lead time of the person's equalisation [s], ≥ 0: the delayed command plus
            ``lead`` times its rate (the lead term ``T_L s + 1`` of McRuer's precision
            model, with which a person offsets part of their own delay and lag; 0: none).
    """

    delay: float = 0.2
    noise_std: float = 0.01
    gain: float = 1.0
    bias: float = 0.0
    lag: float = 0.0
    hold: float = 0.0
    lead: float = 0.0
    noise_gain: float = 0.0
    drift_std: float = 0.0
    drift_time: float = 5.0

    def __post_init__(self) -> None:
        if self.delay < 0.0 or self.noise_std < 0.0:
            raise ValueError("need delay >= 0 and noise_std >= 0")
        if min(self.lag, self.hold, self.lead, self.noise_gain, self.drift_std) < 0.0:
            raise ValueError("need lag, hold, lead, noise_gain and drift_std >= 0")
        if not self.drift_time > 0.0:
            raise ValueError("need drift_time > 0")


class OUDrift:
    """A slow drift: an Ornstein-Uhlenbeck process sampled once per step.

    ``b ← a b + std √(1 - a²) ξ`` with ``a = exp(-dt / time)`` and ξ standard normal keeps
    the stationary std ``std`` at any dt; the first step of an episode draws ``b`` from
    that stationary law. With ``std = 0`` it is 0 and draws nothing.

    Args:
        std: Stationary standard deviation, ≥ 0 (in the units of the drifting signal).
        time: Correlation time [s], > 0.
        dt: Step [s], > 0.
    """

    def __init__(self, std: float, time: float, dt: float) -> None:
        self.std = float(std)
        self._a = math.exp(-dt / time)
        self._kick = self.std * math.sqrt(1.0 - self._a**2)
        self.value: float | None = None
        """The drift now (None before the first step of an episode)."""

    def reset(self) -> None:
        """Start an episode: the next step draws a fresh drift."""
        self.value = None

    def __call__(self, rng: np.random.Generator) -> float:
        """One step: the drift now, drawn from ``rng``."""
        if self.std == 0.0:
            return 0.0
        xi = float(rng.standard_normal())
        if self.value is None:
            self.value = self.std * xi
        else:
            self.value = self._a * self.value + self._kick * xi
        return self.value


def motor_noise_std(floor: float, gain: float, magnitude: float) -> float:
    """Std of motor noise with a floor and a signal-dependent part (Harris & Wolpert 1998):
    ``sqrt(floor² + (gain |magnitude|)²)``; exactly ``floor`` when ``gain`` is 0."""
    if gain == 0.0:
        return floor
    return math.hypot(floor, gain * abs(magnitude))


class SteerChannel:
    """A wheel: the oracle's steering command, delayed and noisy.

    Per step: the reaction delay's FIFO; the lead equalisation; a new correction target
    every ``hold`` (held in between); the neuromuscular lag towards it; gain and bias; the
    drift; motor noise (floor plus signal-dependent); clipped to [-1, 1]. Each stage is off
    at its default except the 0.2 s delay and the 0.01 noise floor.

    Args:
        config: Channel constants.
        dt: Step of the env [s], > 0.
    """

    def __init__(self, config: SteerChannelConfig | None = None, dt: float = 0.1) -> None:
        self.config = config if config is not None else SteerChannelConfig()
        self.dt = float(dt)
        self.delay_steps = round(self.config.delay / self.dt)
        """Length of the delay line [steps]."""
        self.hold_steps = max(1, round(self.config.hold / self.dt))
        """Steps between two corrections [steps]."""
        lag = self.config.lag
        self._follow = 1.0 if lag == 0.0 else 1.0 - math.exp(-self.dt / lag)
        self._drift = OUDrift(self.config.drift_std, self.config.drift_time, self.dt)
        self._fifo: deque[float] = deque()
        self._target = self._previous = 0.0
        self._wheel: float | None = None
        self._since = 0
        self._rng = np.random.default_rng(0)

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode: empty the delay line and the drift; ``rng`` drives the noise."""
        self._fifo.clear()
        self._wheel = None
        self._drift.reset()
        self._rng = rng

    def __call__(self, steer_command: float) -> float:
        """Feed the oracle's command [-1, 1]; returns the wheel's command, clipped to [-1, 1]."""
        config = self.config
        command = float(steer_command)
        if not self._fifo:
            self._fifo.extend([command] * self.delay_steps)
        self._fifo.append(command)
        out = self._fifo.popleft()
        if config.lead > 0.0:
            previous = out if self._wheel is None else self._previous
            self._previous = out
            out += config.lead * (out - previous) / self.dt
        if self._wheel is None:  # already driving: the first command is the wheel's
            self._target = self._wheel = out
            self._since = 0
        else:
            self._since += 1
            if self._since >= self.hold_steps:
                self._target, self._since = out, 0
            if self._follow == 1.0:
                self._wheel = self._target
            else:
                self._wheel += self._follow * (self._target - self._wheel)
        out = self._wheel
        if config.gain != 1.0 or config.bias != 0.0:
            out = config.gain * out + config.bias
        if config.drift_std > 0.0:
            out += self._drift(self._rng)
        if config.noise_std > 0.0 or config.noise_gain > 0.0:
            std = motor_noise_std(config.noise_std, config.noise_gain, out)
            out += std * float(self._rng.standard_normal())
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
        delay: Reaction delay of the head behind the gaze [s], ≥ 0, rounded to whole steps
            (0: the head starts to turn at once, its lag alone).
        noise_gain: Signal-dependent head jitter [-], ≥ 0: the yaw noise std grows by this
            much per radian of |yaw|, on top of ``measurement_noise`` (independent
            variances); the tracker's filter still assumes ``measurement_noise``.
        drift_std: Stationary std of a slow drift of the head yaw off the gaze [rad], ≥ 0
            (an Ornstein-Uhlenbeck bias, new each episode; 0: none).
        drift_time: Correlation time of the drift [s], > 0.
        gaze_time: Look-ahead time of the gaze [s], ≥ 0: the driver looks at the
            centre-line point ``gaze_time * speed + 3 m`` ahead (pure pursuit's rule; the
            default 0.3 s is the 6 m the gain is tuned to). Drivers look further, towards
            the bend's tangent point (Land & Lee 1994), where the fixed gain over-steers.
            Read by the expert (``hfbench.oracles.experts.driving_expert``), which picks
            the point.
    """

    time_constant: float = 0.3
    measurement_noise: float = 0.02
    gain: float = 1.5
    process_noise: float = 2.0
    delay: float = 0.0
    noise_gain: float = 0.0
    drift_std: float = 0.0
    drift_time: float = 5.0
    gaze_time: float = GAZE_TIME

    def __post_init__(self) -> None:
        if self.time_constant <= 0.0 or self.measurement_noise < 0.0:
            raise ValueError("need time_constant > 0 and measurement_noise >= 0")
        if self.process_noise <= 0.0:
            raise ValueError("need process_noise > 0")
        if min(self.delay, self.noise_gain, self.drift_std, self.gaze_time) < 0.0:
            raise ValueError("need delay, noise_gain, drift_std and gaze_time >= 0")
        if not self.drift_time > 0.0:
            raise ValueError("need drift_time > 0")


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
        self.delay_steps = round(self.config.delay / self.dt)
        """Length of the head's delay line behind the gaze [steps]."""
        self._fifo: deque[float] = deque()
        self._drift = OUDrift(self.config.drift_std, self.config.drift_time, self.dt)
        self._yaw: float | None = None
        self._rng = np.random.default_rng(0)

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode: the next gaze sets the head yaw; ``rng`` drives the noise."""
        self._yaw = None
        self._fifo.clear()
        self._drift.reset()
        self._rng = rng

    def __call__(self, gaze_yaw: float) -> float:
        """Feed the gaze angle [rad] (from the heading to where the driver looks, positive
        left); returns the steering command in [-1, 1] (continuous; encode it)."""
        config = self.config
        gaze = float(gaze_yaw)
        if self.delay_steps:
            if not self._fifo:
                self._fifo.extend([gaze] * self.delay_steps)
            self._fifo.append(gaze)
            gaze = self._fifo.popleft()
        kf = self.filter
        if self._yaw is None:
            self._yaw = gaze
            kf.x = np.array([[gaze], [0.0]])
            kf.P = np.diag([self._r, _INITIAL_RATE_VAR])
        else:
            self._yaw = self._decay * self._yaw + (1.0 - self._decay) * gaze
            kf.predict()
        z = self._yaw
        if config.drift_std > 0.0:
            z += self._drift(self._rng)
        if config.measurement_noise > 0.0 or config.noise_gain > 0.0:
            std = motor_noise_std(config.measurement_noise, config.noise_gain, z)
            z += std * float(self._rng.standard_normal())
        kf.update(np.array([[z]]))
        return clamp(self.config.gain * float(kf.x[0, 0]), -1.0, 1.0)
