"""Per-condition statistics for a leaderboard entry, computed over seeds.

Every function here is pure: it takes the per-seed scores of one
(scenario, condition) pair, shape ``(n_seeds,)`` (each seed's mean episode
return), and, where a comparison is made, the baseline ``sac``'s scores of
shape ``(n_baseline_seeds,)``. Definitions follow rliable (Agarwal et al.,
"Deep RL at the Edge of the Statistical Precipice", NeurIPS 2021): the IQM is
the 25 % trimmed mean, CIs are percentile bootstrap CIs, and the probability of
improvement counts ties as one half. Randomness is passed in as a seed or an
``np.random.Generator``; nothing touches the global ``np.random`` state.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from scipy import stats

SeedLike = int | np.random.Generator
"""A seed for ``np.random.default_rng``, or a generator used as is."""

# SciPy 1.15 renamed ``random_state`` to ``rng`` (SPEC 7); the project allows scipy>=1.13.
_BOOTSTRAP_RNG_KWARG = (
    "rng" if "rng" in inspect.signature(stats.bootstrap).parameters else "random_state"
)


def _as_scores(scores: Sequence[float] | np.ndarray, *, allow_empty: bool = False) -> np.ndarray:
    """Flattens scores into a float array of shape ``(n,)``; rejects empty input."""
    array = np.asarray(scores, dtype=float).ravel()
    if array.size == 0 and not allow_empty:
        raise ValueError("scores must contain at least one value")
    return array


def _is_constant(array: np.ndarray) -> bool:
    """Whether all values of a non-empty ``(n,)`` array are equal."""
    return bool(np.all(array == array[0]))


def mean_std(scores: Sequence[float] | np.ndarray) -> tuple[float, float]:
    """Mean and sample standard deviation of the per-seed scores.

    Args:
        scores: Per-seed scores, shape ``(n_seeds,)``; ``n_seeds >= 1``.

    Returns:
        ``(mean, std)``, with ``std`` using ``ddof=1`` and ``0.0`` for one seed.
    """
    x = _as_scores(scores)
    std = float(np.std(x, ddof=1)) if x.size > 1 else 0.0
    return float(np.mean(x)), std


def iqm(scores: Sequence[float] | np.ndarray) -> float:
    """Interquartile mean: the mean of the middle 50 % of the flattened scores.

    Same as rliable's ``aggregate_iqm``: ``scipy.stats.trim_mean(x, 0.25)``.

    Args:
        scores: Per-seed scores, shape ``(n_seeds,)`` (any shape is flattened).

    Returns:
        The 25 %-trimmed mean.
    """
    return float(stats.trim_mean(_as_scores(scores), proportiontocut=0.25))


def _iqm_along(x: np.ndarray, axis: int = -1) -> np.ndarray:
    """Vectorised IQM for ``scipy.stats.bootstrap``; ``x`` has shape ``(..., n)``."""
    return stats.trim_mean(x, proportiontocut=0.25, axis=axis)


def iqm_ci(
    scores: Sequence[float] | np.ndarray,
    seed: SeedLike,
    confidence: float = 0.95,
    n_resamples: int = 2000,
) -> tuple[float, float]:
    """Percentile bootstrap confidence interval of the IQM.

    Args:
        scores: Per-seed scores, shape ``(n_seeds,)``.
        seed: Seed (or generator) for ``np.random.default_rng``.
        confidence: Confidence level in ``(0, 1)``.
        n_resamples: Number of bootstrap resamples.

    Returns:
        ``(low, high)``. Degenerate input (one seed, or all scores equal) gives
        ``(iqm, iqm)`` without calling the bootstrap, which would warn and return NaN.
    """
    x = _as_scores(scores)
    point = iqm(x)
    if x.size < 2 or _is_constant(x):
        return point, point
    result = stats.bootstrap(
        (x,),
        _iqm_along,
        n_resamples=n_resamples,
        vectorized=True,
        confidence_level=confidence,
        method="percentile",
        **{_BOOTSTRAP_RNG_KWARG: np.random.default_rng(seed)},
    )
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


def _improvement_along(x: np.ndarray, y: np.ndarray, axis: int = -1) -> np.ndarray:
    """Vectorised improvement in [%] of mean ``x`` over mean ``y`` along ``axis``."""
    base = np.mean(y, axis=axis)
    with np.errstate(divide="ignore", invalid="ignore"):
        return 100.0 * (np.mean(x, axis=axis) - base) / np.abs(base)


def improvement_percent(
    scores: Sequence[float] | np.ndarray, baseline: Sequence[float] | np.ndarray
) -> float:
    """Relative improvement of the mean score over the baseline's mean.

    Args:
        scores: Per-seed scores of the condition, shape ``(n_seeds,)``.
        baseline: Per-seed scores of the baseline, shape ``(n_baseline_seeds,)``.

    Returns:
        ``100 * (mean(scores) - mean(baseline)) / |mean(baseline)|`` in [%];
        NaN if the baseline mean is 0.
    """
    x, y = _as_scores(scores), _as_scores(baseline)
    base = float(np.mean(y))
    if base == 0.0:
        return math.nan
    return 100.0 * (float(np.mean(x)) - base) / abs(base)


def improvement_ci(
    scores: Sequence[float] | np.ndarray,
    baseline: Sequence[float] | np.ndarray,
    seed: SeedLike,
    confidence: float = 0.95,
    n_resamples: int = 2000,
) -> tuple[float, float]:
    """Stratified percentile bootstrap CI of the improvement in [%].

    Each group is resampled independently (``scipy.stats.bootstrap`` on two
    samples, ``paired=False``), as seeds of different conditions are unrelated.

    Args:
        scores: Per-seed scores of the condition, shape ``(n_seeds,)``.
        baseline: Per-seed scores of the baseline, shape ``(n_baseline_seeds,)``.
        seed: Seed (or generator) for ``np.random.default_rng``.
        confidence: Confidence level in ``(0, 1)``.
        n_resamples: Number of bootstrap resamples.

    Returns:
        ``(low, high)`` in [%]. Degenerate input (a group with one seed, both
        groups constant, or a baseline mean of 0) gives ``(point, point)``, where
        ``point`` is :func:`improvement_percent` (NaN for a zero baseline mean).
    """
    x, y = _as_scores(scores), _as_scores(baseline)
    point = improvement_percent(x, y)
    if x.size < 2 or y.size < 2 or (_is_constant(x) and _is_constant(y)) or math.isnan(point):
        return point, point
    result = stats.bootstrap(
        (x, y),
        _improvement_along,
        n_resamples=n_resamples,
        vectorized=True,
        paired=False,
        confidence_level=confidence,
        method="percentile",
        **{_BOOTSTRAP_RNG_KWARG: np.random.default_rng(seed)},
    )
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


def welch_p(scores: Sequence[float] | np.ndarray, baseline: Sequence[float] | np.ndarray) -> float:
    """Two-sided p-value of Welch's t-test (unequal variances).

    Args:
        scores: Per-seed scores of the condition, shape ``(n_seeds,)``.
        baseline: Per-seed scores of the baseline, shape ``(n_baseline_seeds,)``.

    Returns:
        The p-value; NaN when a group has fewer than 2 values or both have zero variance.
    """
    x, y = _as_scores(scores, allow_empty=True), _as_scores(baseline, allow_empty=True)
    if x.size < 2 or y.size < 2 or (_is_constant(x) and _is_constant(y)):
        return math.nan
    return float(stats.ttest_ind(x, y, equal_var=False).pvalue)


def mann_whitney_p(
    scores: Sequence[float] | np.ndarray, baseline: Sequence[float] | np.ndarray
) -> float:
    """Two-sided p-value of the Mann–Whitney U test.

    Args:
        scores: Per-seed scores of the condition, shape ``(n_seeds,)``.
        baseline: Per-seed scores of the baseline, shape ``(n_baseline_seeds,)``.

    Returns:
        The p-value; NaN when either group is empty.
    """
    x, y = _as_scores(scores, allow_empty=True), _as_scores(baseline, allow_empty=True)
    if x.size == 0 or y.size == 0:
        return math.nan
    return float(stats.mannwhitneyu(x, y, alternative="two-sided").pvalue)


def probability_of_improvement(
    scores: Sequence[float] | np.ndarray, baseline: Sequence[float] | np.ndarray
) -> float:
    """``P(X > Y) + 0.5 P(X = Y)`` over all pairs of a condition seed and a baseline seed.

    rliable's ``probability_of_improvement`` for one task, computed exactly from
    the ``n_seeds * n_baseline_seeds`` pairs (the Mann–Whitney U statistic / (n m)).

    Args:
        scores: Per-seed scores of the condition ``X``, shape ``(n_seeds,)``.
        baseline: Per-seed scores of the baseline ``Y``, shape ``(n_baseline_seeds,)``.

    Returns:
        A probability in ``[0, 1]``; NaN when either group is empty.
    """
    x, y = _as_scores(scores, allow_empty=True), _as_scores(baseline, allow_empty=True)
    if x.size == 0 or y.size == 0:
        return math.nan
    greater = x[:, None] > y[None, :]  # (n_seeds, n_baseline_seeds)
    equal = x[:, None] == y[None, :]
    return float(np.mean(greater + 0.5 * equal))


def first_success_episode(successes: Iterable[bool]) -> int | None:
    """1-based index of the first episode that completed a lap.

    Args:
        successes: Per-episode lap completion flags, shape ``(n_episodes,)``.

    Returns:
        The 1-based episode index of the first ``True``, or ``None`` if there is none.
    """
    for episode, success in enumerate(successes, start=1):
        if success:
            return episode
    return None


def median_or_none(values: Iterable[float | None]) -> float | None:
    """Median of the values that are not ``None``.

    Args:
        values: e.g. per-seed first-success episodes, shape ``(n_seeds,)``.

    Returns:
        The median as a float, or ``None`` if every value is ``None`` (or there are none).
    """
    present = [v for v in values if v is not None]
    if not present:
        return None
    return float(np.median(np.asarray(present, dtype=float)))


@dataclasses.dataclass(frozen=True)
class ConditionStats:
    """Statistics of one (scenario, condition) over seeds, as shown on the leaderboard."""

    n_seeds: int
    """Number of seeds the condition was run with."""
    mean: float
    """Mean of the per-seed scores [return]."""
    std: float
    """Sample standard deviation (``ddof=1``) of the per-seed scores [return]; 0 for one seed."""
    iqm: float
    """Interquartile mean of the per-seed scores [return]."""
    iqm_ci_low: float
    """Lower end of the percentile bootstrap CI of the IQM [return]."""
    iqm_ci_high: float
    """Upper end of the percentile bootstrap CI of the IQM [return]."""
    improvement_pct: float | None
    """Improvement of the mean over the baseline's mean [%]; None for the baseline."""
    improvement_ci_low: float | None
    """Lower end of the stratified bootstrap CI of the improvement [%]; None for the baseline."""
    improvement_ci_high: float | None
    """Upper end of the stratified bootstrap CI of the improvement [%]; None for the baseline."""
    welch_p: float | None
    """Two-sided Welch t-test p-value against the baseline; None for the baseline."""
    mann_whitney_p: float | None
    """Two-sided Mann–Whitney U p-value against the baseline; None for the baseline."""
    prob_improvement: float | None
    """P(X > Y) + 0.5 P(X = Y) against the baseline, in [0, 1]; None for the baseline."""

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict of all fields: Python ints/floats, NaN and ±inf turned into None."""
        out: dict[str, Any] = {}
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if isinstance(value, float | np.floating):
                value = float(value) if math.isfinite(value) else None
            elif isinstance(value, np.integer):
                value = int(value)
            out[field.name] = value
        return out


def summarize(
    scores: Sequence[float] | np.ndarray,
    baseline: Sequence[float] | np.ndarray | None,
    seed: SeedLike,
) -> ConditionStats:
    """Bundles every statistic of one condition.

    Args:
        scores: Per-seed scores of the condition, shape ``(n_seeds,)``.
        baseline: Per-seed scores of the baseline, shape ``(n_baseline_seeds,)``,
            or ``None`` when ``scores`` are the baseline's own (comparison fields are None).
        seed: Seed (or generator) for both bootstrap CIs.

    Returns:
        The condition's :class:`ConditionStats`.
    """
    x = _as_scores(scores)
    mean, std = mean_std(x)
    low, high = iqm_ci(x, seed)
    comparison: dict[str, float | None] = dict.fromkeys(
        (
            "improvement_pct",
            "improvement_ci_low",
            "improvement_ci_high",
            "welch_p",
            "mann_whitney_p",
            "prob_improvement",
        )
    )
    if baseline is not None:
        y = _as_scores(baseline)
        imp_low, imp_high = improvement_ci(x, y, seed)
        comparison = {
            "improvement_pct": improvement_percent(x, y),
            "improvement_ci_low": imp_low,
            "improvement_ci_high": imp_high,
            "welch_p": welch_p(x, y),
            "mann_whitney_p": mann_whitney_p(x, y),
            "prob_improvement": probability_of_improvement(x, y),
        }
    return ConditionStats(
        n_seeds=int(x.size),
        mean=mean,
        std=std,
        iqm=iqm(x),
        iqm_ci_low=low,
        iqm_ci_high=high,
        **comparison,
    )
