"""Experts that stand in for the human: oracles reading the true state, the human-like
channels they speak through, and the encodings of their feedback."""

from hfbench.oracles.controllers.lateral_lqr import LateralLQR
from hfbench.oracles.controllers.pendulum_lqr import PendulumLQR
from hfbench.oracles.controllers.pure_pursuit import PurePursuit
from hfbench.oracles.controllers.speed_keeper import SpeedKeeper
from hfbench.oracles.experts.driving_expert import DrivingExpert, make_driving_expert
from hfbench.oracles.human_model.quantizer import Quantizer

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
