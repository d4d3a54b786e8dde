"""The simulated human of the driving conditions: oracle → channel → encoding.

``DrivingExpert`` reads only ``env.privileged_state()`` (the truth, never the camera):

* steer channel — the steering oracle (LQR or pure pursuit) gives a command, the wheel
  (``SteerChannel``) delays it and adds motor noise;
* head channel — the driver looks at the oracle's look-ahead point; the gaze yaw (from
  the car's heading to that point) drives the head (``HeadChannel``: lag, tracker noise,
  Kalman filter, gain). Pure pursuit has a look-ahead point of its own. LQR has none, so
  its head expert looks at the centre-line point at pure pursuit's look-ahead distance
  (``PurePursuitConfig()``'s rule) — the same point: with the head channel only the gaze
  matters, and the two head experts drive alike. That keeps the head channel's gain,
  tuned to that distance, right for both. A head config's ``gaze_time`` moves that
  point further ahead (a person's gaze towards the tangent point), where the gain is off;

then the steering command is encoded (``encodings.encode``: continuous or 50 bins);
``CombinedDrivingExpert`` runs both channels at once and gives their binned mean. The
throttle is the ``SpeedKeeper``'s in every condition and is not encoded: the paper's
human fed back the steering only, so the conditions differ in the steering channel alone.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np

from hfbench.oracles.controllers.lateral_lqr import LateralLQR
from hfbench.oracles.controllers.pure_pursuit import PurePursuit, PurePursuitConfig
from hfbench.oracles.controllers.speed_keeper import SpeedKeeper
from hfbench.oracles.experts.expert import ExpertCommand
from hfbench.oracles.human_model.channels import (
    HeadChannel,
    HeadChannelConfig,
    SteerChannel,
    SteerChannelConfig,
)
from hfbench.oracles.human_model.encodings import CHANNELS, ENCODINGS, encode
from hfbench.oracles.human_model.quantizer import DEFAULT_BINS, Quantizer
from hfbench.scenarios.common.scalar import wrap_angle
from hfbench.scenarios.envs.driving_env import DrivingState
from hfbench.scenarios.envs.unwrapped import driving_env

ORACLES = ("lqr", "pure_pursuit")


def gaze_yaw(state: DrivingState, point: tuple[float, float]) -> float:
    """Yaw [rad] in [-π, π) from the car's heading to ``point`` (x, y) [m], positive left."""
    angle = math.atan2(point[1] - state.y, point[0] - state.x) - state.heading
    return float(wrap_angle(angle))


class DrivingExpert:
    """Expert (``hfbench.oracles.experts.expert.Expert``) of the driving scenarios.

    Args:
        channel: ``"steer"`` or ``"head"``.
        encoding: ``"continuous"`` or ``"discrete"``.
        steer_oracle: The steering oracle (``.steer(state)``), used by the steer channel.
        gaze: Gives the look-ahead point (``.lookahead_point(state)``), used by the head
            channel.
        quantizer: Bins of the encoding.
        steer_config: Wheel constants.
        head_config: Head constants.
        speed: Throttle oracle; defaults to ``SpeedKeeper()``.

    Raises:
        ValueError: Unknown channel or encoding.
    """

    def __init__(
        self,
        channel: str,
        encoding: str,
        steer_oracle: LateralLQR | PurePursuit,
        gaze: PurePursuit,
        quantizer: Quantizer,
        steer_config: SteerChannelConfig | None = None,
        head_config: HeadChannelConfig | None = None,
        speed: SpeedKeeper | None = None,
    ) -> None:
        if channel not in CHANNELS:
            raise ValueError(f"unknown channel {channel!r} (choose from: {', '.join(CHANNELS)})")
        if encoding not in ENCODINGS:
            raise ValueError(f"unknown encoding {encoding!r} (choose from: {', '.join(ENCODINGS)})")
        self.channel = channel
        self.encoding = encoding
        self.steer_oracle = steer_oracle
        self.gaze = gaze
        self.quantizer = quantizer
        self.steer_config = steer_config if steer_config is not None else SteerChannelConfig()
        self.head_config = head_config if head_config is not None else HeadChannelConfig()
        self.speed = speed if speed is not None else SpeedKeeper()
        self._signal: SteerChannel | HeadChannel | None = None
        self._rng = np.random.default_rng(0)
        self._last_raw = float("nan")
        self.last_command: ExpertCommand | None = None

    def _signal_for(self, dt: float) -> SteerChannel | HeadChannel:
        """The channel, built for the env's dt on first use (and again if dt changes)."""
        signal = self._signal
        if signal is None or signal.dt != dt:
            if self.channel == "steer":
                signal = SteerChannel(self.steer_config, dt)
            else:
                signal = HeadChannel(self.head_config, dt)
            signal.reset(self._rng)
            self._signal = signal
        return signal

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode: clear delay line and filter; ``rng`` drives all the noise."""
        self._rng = rng
        if self._signal is not None:
            self._signal.reset(rng)

    def steer(self, state: DrivingState) -> float:
        """The encoded steering feedback [-1, 1] for the true state (advances the channel)."""
        self._last_raw = self._advance(state)
        return encode(self._last_raw, self.encoding, self.channel, self.quantizer, self._rng)

    def _advance(self, state: DrivingState) -> float:
        """One env step of the channel: the human's raw (unencoded) output now."""
        signal = self._signal_for(state.dt)
        if self.channel == "steer":
            return signal(self.steer_oracle.steer(state))
        return signal(gaze_yaw(state, self.gaze.lookahead_point(state)))

    def observe(self, env: gym.Env) -> None:
        """A step on which the policy acts: the human keeps watching, so the reaction delay
        and the head lag run in env time, not only on the expert's own steps."""
        self._advance(driving_env(env).privileged_state())

    def act(self, env: gym.Env) -> np.ndarray:
        """``[steer, throttle]`` (float32) for the unwrapped driving env's current state."""
        state = driving_env(env).privileged_state()
        action = np.array([self.steer(state), self.speed.throttle(state)], dtype=np.float32)
        raw = np.array([self._last_raw, action[1]], dtype=np.float32)
        self.last_command = ExpertCommand(raw, action.copy())
        return action


class CombinedDrivingExpert:
    """Head and steering feedback together (the paper's future work, Sec. 9).

    The driver steers the wheel and turns the head at once; both channels run every step
    (each with its own delay, lag and noise) and are each encoded in ``--bins`` bins; the
    feedback is their mean, snapped back to the bins, so the car still receives one of
    the discrete commands (a tie between two bins goes to the one nearer zero). Where the two
    agree the command is theirs; where one lags or jitters, the other halves its error.

    Args:
        steer: The steer-channel expert (discrete encoding).
        head: The head-channel expert (discrete encoding).
        quantizer: The bins the mean is snapped to (those of both experts).
    """

    def __init__(self, steer: DrivingExpert, head: DrivingExpert, quantizer: Quantizer) -> None:
        self.steer_expert = steer
        self.head_expert = head
        self.quantizer = quantizer
        self.last_command: ExpertCommand | None = None

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode on both channels; ``rng`` drives all the noise."""
        self.steer_expert.reset(rng)
        self.head_expert.reset(rng)

    def observe(self, env: gym.Env) -> None:
        """A policy step: both channels keep running."""
        self.steer_expert.observe(env)
        self.head_expert.observe(env)

    def act(self, env: gym.Env) -> np.ndarray:
        """``[steer, throttle]`` (float32): the binned mean of both channels' commands."""
        steer = self.steer_expert.act(env)
        head = self.head_expert.act(env)
        mean = 0.5 * (float(steer[0]) + float(head[0]))
        # Two centres an odd number of bins apart average to a bin edge: the tie goes to
        # the bin nearer zero (the gentler command), not always to the upper bin.
        nudged = mean - math.copysign(1e-6 * self.quantizer.width, mean)
        action = steer.copy()
        action[0] = float(self.quantizer(nudged))
        raw = np.array([mean, action[1]], dtype=np.float32)
        self.last_command = ExpertCommand(raw, action.copy())
        return action


def make_steer_oracle(oracle: str) -> LateralLQR | PurePursuit:
    """The steering oracle named ``oracle`` (``"lqr"`` or ``"pure_pursuit"``), default config.

    Raises:
        ValueError: Unknown name.
    """
    if oracle == "lqr":
        return LateralLQR()
    if oracle == "pure_pursuit":
        return PurePursuit()
    raise ValueError(f"unknown oracle {oracle!r} (choose from: {', '.join(ORACLES)})")


def make_steer_and_gaze(
    oracle: str, head_config: HeadChannelConfig | None = None
) -> tuple[LateralLQR | PurePursuit, PurePursuit]:
    """The steering oracle named ``oracle`` and the pure pursuit whose look-ahead point the
    head channel's driver looks at (the steering oracle itself when it is a pure pursuit
    with the gaze's look-ahead time).

    Args:
        oracle: ``"lqr"`` or ``"pure_pursuit"``.
        head_config: Its ``gaze_time`` [s] sets the gaze's look-ahead rule; None = the
            default (pure pursuit's own).

    Raises:
        ValueError: Unknown name.
    """
    steer_oracle = make_steer_oracle(oracle)
    gaze_time = (head_config or HeadChannelConfig()).gaze_time
    if isinstance(steer_oracle, PurePursuit) and steer_oracle.config.gain == gaze_time:
        return steer_oracle, steer_oracle
    return steer_oracle, PurePursuit(PurePursuitConfig(gain=gaze_time))


def make_driving_expert(
    channel: str,
    encoding: str,
    oracle: str,
    bins: int = DEFAULT_BINS,
    steer_config: SteerChannelConfig | None = None,
    head_config: HeadChannelConfig | None = None,
) -> DrivingExpert:
    """The simulated human for a channel, encoding and oracle, with default constants.

    Args:
        channel: ``"steer"`` or ``"head"``.
        encoding: ``"continuous"`` or ``"discrete"``.
        oracle: ``"lqr"`` or ``"pure_pursuit"``; for the head channel it only decides
            where the driver looks, and both look at the same point (module docstring).
        bins: Equal bins over [-1, 1] of the discrete encoding, ≥ 1.
        steer_config: Wheel constants (e.g. a person's fitted twin); None = defaults.
        head_config: Head constants; None = defaults.

    Raises:
        ValueError: Unknown channel, encoding or oracle, or bins < 1.
    """
    steer_oracle, gaze = make_steer_and_gaze(oracle, head_config)
    return DrivingExpert(
        channel,
        encoding,
        steer_oracle,
        gaze,
        Quantizer(-1.0, 1.0, bins),
        steer_config=steer_config,
        head_config=head_config,
    )
