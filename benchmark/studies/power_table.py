"""The powered study's sizing table (``results/power_table.json``; docs/design-notes.md,
"The powered study").

For two groups of ``n`` seeds with a common standard deviation ``s``, the minimum detectable
effect of the two-sided Welch test at ``MDE_ALPHA`` with ``MDE_POWER`` is ``k(n) · s``;
``k`` comes from ``analysis.statistics.minimum_detectable_effect`` on unit-spread samples.
With ``c`` the pooled coefficient of variation, a relative difference ``d`` needs the
smallest ``n`` with ``k(n) · c ≤ d``.

Run: ``python -m hfbench.studies.power_table [OUT.json]``.
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np

from hfbench.analysis.statistics import MDE_ALPHA, MDE_POWER, minimum_detectable_effect
from hfbench.studies.study_output import write_result

SEEDS = tuple(range(3, 101))
TARGET_DIFFERENCE = 0.15  # the 15 % difference
SPREADS = (0.05, 0.08, 0.10, 0.12, 0.15, 0.17, 0.20, 0.25, 0.30)


def unit_spread_sample(n: int) -> np.ndarray:
    """``n`` evenly spaced values with mean 0 and sample standard deviation exactly 1."""
    values = np.linspace(-1.0, 1.0, n)
    return values / values.std(ddof=1)


def k_of(n: int) -> float:
    """MDE of two ``n``-seed groups in units of their common standard deviation, > 0."""
    sample = unit_spread_sample(n)
    effect = minimum_detectable_effect(sample, sample)
    assert effect is not None
    return effect


def seeds_needed(spread: float, difference: float, table: dict[int, float]) -> int | None:
    """The fewest seeds per group with ``k(n) · spread ≤ difference``; None past the table."""
    return next((n for n, k in sorted(table.items()) if k * spread <= difference), None)


def power_table() -> dict[str, Any]:
    """``k(n)`` for every ``n`` in ``SEEDS`` and the seeds each spread in ``SPREADS`` needs."""
    table = {n: k_of(n) for n in SEEDS}
    return {
        "alpha": MDE_ALPHA,
        "power": MDE_POWER,
        "test": "two-sided Welch, noncentral t (analysis.statistics.minimum_detectable_effect)",
        "k_of_seeds": {str(n): round(k, 4) for n, k in table.items()},
        "target_difference": TARGET_DIFFERENCE,
        "seeds_for_target": {
            f"{c:.2f}": seeds_needed(c, TARGET_DIFFERENCE, table) for c in SPREADS
        },
    }


def main(argv: list[str] | None = None) -> int:
    """Print the table, or write it to ``argv[0]``."""
    return write_result(power_table(), sys.argv[1:] if argv is None else argv)


if __name__ == "__main__":
    raise SystemExit(main())
