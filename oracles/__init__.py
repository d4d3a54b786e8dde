"""Experts that stand in for the human: oracles reading the true state, the human-like
channels they speak through, and the encodings of their feedback."""

from hfbench.oracles.driving_expert import DrivingExpert, make_driving_expert
from hfbench.oracles.lateral_lqr import LateralLQR
from hfbench.oracles.pendulum_lqr import PendulumLQR
from hfbench.oracles.pure_pursuit import PurePursuit
from hfbench.oracles.quantizer import Quantizer
from hfbench.oracles.speed_keeper import SpeedKeeper

LQR = LateralLQR  # the road LQR under the name the design uses

__all__ = [
    "LQR",
    "DrivingExpert",
    "LateralLQR",
    "PendulumLQR",
    "PurePursuit",
    "Quantizer",
    "SpeedKeeper",
    "make_driving_expert",
]
