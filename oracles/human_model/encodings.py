"""Continuous and discrete encodings of a channel's steering feedback (paper, Sec. 5.1).

* ``discrete`` — the centre of the quantizer's bin (50 equal bins over [-1, 1] by
  default): "We discretized [-1, 1] with 50 equal-sized bins".
* ``continuous`` on the steer channel — the wheel's value as is.
* ``continuous`` on the head channel — the Wii remote "only generates discrete actions",
  so the paper's continuous head feedback is the discrete reading plus "a noise in the
  range of bin distance": here uniform on (-w/2, w/2), w the bin width, then clipped to
  [-1, 1]. It stays within the reading's own bin.
"""

from __future__ import annotations

import numpy as np

from hfbench.oracles.human_model.quantizer import Quantizer
from hfbench.scenarios.common.scalar import clamp

ENCODINGS = ("continuous", "discrete")
CHANNELS = ("steer", "head")


def encode(
    value: float,
    encoding: str,
    channel: str,
    quantizer: Quantizer,
    rng: np.random.Generator,
) -> float:
    """The feedback a channel gives for ``value`` in the chosen encoding.

    Args:
        value: The channel's steering command in [-1, 1].
        encoding: ``"continuous"`` or ``"discrete"``.
        channel: ``"steer"`` or ``"head"``.
        quantizer: The bins of the discrete encoding (and of the head's reading).
        rng: Draws the head-continuous noise (untouched otherwise).

    Returns:
        The encoded command.

    Raises:
        ValueError: Unknown encoding or channel.
    """
    if encoding not in ENCODINGS:
        raise ValueError(f"unknown encoding {encoding!r} (choose from: {', '.join(ENCODINGS)})")
    if channel not in CHANNELS:
        raise ValueError(f"unknown channel {channel!r} (choose from: {', '.join(CHANNELS)})")
    if encoding == "continuous" and channel == "steer":
        return float(value)
    reading = float(quantizer(value))
    if encoding == "discrete":
        return reading
    half = 0.5 * quantizer.width
    noisy = reading + float(rng.uniform(-half, half))
    return clamp(noisy, quantizer.low, quantizer.high)
