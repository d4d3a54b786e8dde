"""Seed streams: how the one seed of a run becomes the seeds of its parts.

Training (``run.py``), ``hfbench drive`` and the thresholds derive their generators here, so
the same seed gives the same expert noise and the same resets wherever it is used. The
global generators (Python, numpy, torch) are seeded by SB3's ``set_random_seed``.
"""

from __future__ import annotations

import numpy as np

EXPERT_NOISE_STREAM = 7  # spawn key of the expert's noise generator: default_rng([seed, 7])
EVAL_SEED_OFFSET = 1_000_003  # evaluation resets start here: they never replay training's


def expert_rng(seed: int) -> np.random.Generator:
    """The generator of the expert's noise (channels, head tracker) of a run with ``seed``."""
    return np.random.default_rng([seed, EXPERT_NOISE_STREAM])


def eval_seed(seed: int) -> int:
    """The seed of the first evaluation reset of a run with ``seed``."""
    return seed + EVAL_SEED_OFFSET
