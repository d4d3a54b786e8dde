"""Encodings of the expert's action: continuous (as is) or discrete (snapped to equal bins).

Paper, section 5.1: "We discretized [-1, 1] with 50 equal-sized bins"; the discrete feedback
is the centre of the bin an action falls in. SAC's own action space stays continuous.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DEFAULT_BINS = 50


@dataclass(frozen=True)
class Quantizer:
    """Snap values to the centres of ``bins`` equal bins over ``[low, high]``.

    Attributes:
        low: Lower end of the range (same unit as the values).
        high: Upper end of the range, > low.
        bins: Number of equal bins, >= 1.
    """

    low: float = -1.0
    high: float = 1.0
    bins: int = DEFAULT_BINS

    def __post_init__(self) -> None:
        if self.bins < 1:
            raise ValueError(f"bins must be >= 1, got {self.bins}")
        if not self.high > self.low:
            raise ValueError(f"need high > low, got [{self.low}, {self.high}]")

    @property
    def width(self) -> float:
        """Width of one bin."""
        return (self.high - self.low) / self.bins

    @property
    def centres(self) -> np.ndarray:
        """The ``bins`` bin centres, ascending, shape (bins,)."""
        return self.low + self.width * (np.arange(self.bins) + 0.5)

    def bin_index(self, values: np.ndarray | float) -> np.ndarray:
        """Index of the bin each value falls in; values outside the range go to the end bins."""
        index = np.floor((np.asarray(values, dtype=np.float64) - self.low) / self.width)
        return np.clip(index, 0, self.bins - 1).astype(np.int64)

    def __call__(self, values: np.ndarray | float) -> np.ndarray:
        """Snap values to their bin centres (computed as ``centres[index]``, so a centre maps
        exactly to itself)."""
        return self.centres[self.bin_index(values)]
