"""Experts that stand in for the human: oracles reading the true state, the human-like
channels they speak through, and the encodings of their feedback."""

from __future__ import annotations

import importlib
from typing import Any

# Name → (module, attribute): imported on first use (PEP 562), so that importing one oracle
# module (a CLI command's help, ``hfbench list``) does not import them all, SciPy and
# filterpy with them.
_LAZY = {
    "LQR": ("hfbench.oracles.controllers.lateral_lqr", "LateralLQR"),  # the design's name
    "DrivingExpert": ("hfbench.oracles.experts.driving_expert", "DrivingExpert"),
    "LateralLQR": ("hfbench.oracles.controllers.lateral_lqr", "LateralLQR"),
    "PendulumLQR": ("hfbench.oracles.controllers.pendulum_lqr", "PendulumLQR"),
    "PurePursuit": ("hfbench.oracles.controllers.pure_pursuit", "PurePursuit"),
    "Quantizer": ("hfbench.oracles.human_model.quantizer", "Quantizer"),
    "SpeedKeeper": ("hfbench.oracles.controllers.speed_keeper", "SpeedKeeper"),
    "make_driving_expert": ("hfbench.oracles.experts.driving_expert", "make_driving_expert"),
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module 'hfbench.oracles' has no attribute {name!r}")
    module, attribute = _LAZY[name]
    return getattr(importlib.import_module(module), attribute)
