"""Two scalar helpers every layer shares: wrap an angle, clamp a value.

Written as comparisons, not ``min``/``max`` or ``np.clip``: they run in the env's and the
oracles' per-step paths, where a call of numpy on a float costs more than the step's math.
"""

from __future__ import annotations

import math
from typing import overload

import numpy as np

_TWO_PI = 2.0 * math.pi


@overload
def wrap_angle(a: float) -> float: ...
@overload
def wrap_angle(a: np.ndarray) -> np.ndarray: ...
def wrap_angle(a: float | np.ndarray) -> float | np.ndarray:
    """An angle [rad] (a float or an array of any shape) wrapped into [-π, π)."""
    return (a + math.pi) % _TWO_PI - math.pi


def clamp(value: float, low: float, high: float) -> float:
    """``value`` limited to [low, high] (``low <= high``)."""
    return low if value < low else (high if value > high else value)
