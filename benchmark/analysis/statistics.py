"""Per-condition statistics for a leaderboard entry, computed over seeds.

Every function here is pure: it takes the per-seed scores of one
(scenario, condition) pair, shape ``(n_seeds,)`` (each seed's mean episode
return), and, where a comparison is made, the baseline ``sac``'s scores of
shape ``(n_baseline_seeds,)``. Definitions follow rliable (Agarwal et al.,
"Deep RL at the Edge of the Statistical Precipice", NeurIPS 2021): the IQM is
the 25 % trimmed mean, CIs are percentile bootstrap CIs, and the probability of
improvement counts ties as one half. The IQM, the stratified bootstrap CIs and the
probability of improvement are rliable's own (``rliable.metrics``,
``rliable.library.get_interval_estimates``); scipy keeps Welch's and the Mann–Whitney tests.

Bootstrap CIs are too narrow at a handful of seeds, so means get Student-t intervals,
differences of means Welch intervals, and the improvement [%] the Welch interval below
``SMALL_SAMPLE_SEEDS`` seeds; each comparison also states its minimum detectable effect (80 %
power, two-sided alpha 0.05, noncentral t). One seed gets no interval (None), never a point
posing as one (docs/design-notes.md, Measures that resolve).

Randomness is passed in as a seed or an ``np.random.Generator``. rliable 1.2 draws its
bootstrap indices from the global ``np.random`` whatever ``random_state`` it is given
(``StratifiedBootstrap.update_indices``), so :func:`seeded_global_numpy` seeds the global
state for the call and puts the caller's state back afterwards.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from typing import Any

import numpy as np
from rliable import metrics
from scipy import optimize, stats

SeedLike = int | np.random.Generator
"""A seed for ``np.random.default_rng``, or a generator used as is."""

BOOTSTRAP_METHOD = "percentile"
SMALL_SAMPLE_SEEDS = 10
"""Below this many seeds in a group, means and differences get Student-t / Welch intervals."""
CONFIDENCE = 0.95
MDE_POWER = 0.8
"""Power at which the minimum detectable effect of a comparison is stated."""
MDE_ALPHA = 0.05
"""Two-sided significance level of the minimum detectable effect."""


def seed_int(seed: SeedLike) -> int:
    """A 32-bit seed drawn from ``np.random.default_rng(seed)`` (equal for ``3`` and
    ``np.random.default_rng(3)``), for the legacy global generator rliable reads."""
    return int(np.random.default_rng(seed).integers(2**32 - 1))


@contextlib.contextmanager
def seeded_global_numpy(seed: SeedLike) -> Iterator[None]:
    """Seed the global ``np.random`` for the block, then restore the caller's state.

    rliable's bootstraps draw resampling indices with ``np.random.choice``; seeding here makes
    each call reproducible without changing what the caller's global generator yields next.
    arch (under rliable) warns that ``random_state`` is deprecated; that warning is silenced.
    """
    state = np.random.get_state()
    np.random.seed(seed_int(seed))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)
            yield
    finally:
        np.random.set_state(state)


def interval_estimates(
    score_dict: Mapping[str, np.ndarray | list[np.ndarray]],
    func: Callable[..., np.ndarray],
    seed: SeedLike,
    confidence: float = 0.95,
    n_resamples: int = 2000,
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """rliable's stratified percentile bootstrap, reproducible from ``seed``.

    Args:
        score_dict: Per key, a score matrix of shape ``(n_runs, n_tasks, ...)``, or a list of
            such matrices resampled independently (e.g. a condition and its baseline).
        func: The statistic, returning a 1-D array, e.g. ``lambda s: np.array([iqm(s)])``.
        seed: Seed (or generator) of the resampling.
        confidence: Confidence level in ``(0, 1)``.
        n_resamples: Number of bootstrap resamples.

    Returns:
        ``(points, intervals)``: per key the statistic, shape ``(k,)``, and its CI, shape
        ``(2, k)`` (row 0 the lower ends, row 1 the upper ends).
    """
    # Imported here: rliable.library pulls in arch and pandas (seconds), which only a
    # bootstrap over two or more seeds needs.
    from rliable import library as rly

    with seeded_global_numpy(seed):
        return rly.get_interval_estimates(
            score_dict,
            func,
            method=BOOTSTRAP_METHOD,
            reps=n_resamples,
            confidence_interval_size=confidence,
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

    rliable's ``aggregate_iqm`` (``scipy.stats.trim_mean(x, 0.25)`` of all values).

    Args:
        scores: Per-seed scores, shape ``(n_seeds,)`` (any shape is flattened).

    Returns:
        The 25 %-trimmed mean.
    """
    return float(metrics.aggregate_iqm(_as_scores(scores)))


def trimmed_mean_along_first_axis(scores: np.ndarray) -> np.ndarray:
    """The IQM of each column: ``scipy.stats.trim_mean(scores, 0.25, axis=0)``, as rliable
    defines it, without scipy's per-call argument handling (about 1 ms, which a bootstrap
    would pay 2000 times per CI).

    Args:
        scores: Shape ``(n, ...)``; the IQM is taken over the first axis.

    Returns:
        Shape ``scores.shape[1:]``.
    """
    n = scores.shape[0]
    cut = int(0.25 * n)  # scipy's lowercut: the same number of values dropped at each end
    return np.sort(scores, axis=0)[cut : n - cut].mean(axis=0)


def _iqm_vector(scores: np.ndarray) -> np.ndarray:
    """The IQM of all values, as rliable's bootstrap wants it: shape ``(1,)``."""
    return np.array([trimmed_mean_along_first_axis(scores.ravel())])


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
    _, intervals = interval_estimates({"x": x[:, None]}, _iqm_vector, seed, confidence, n_resamples)
    return float(intervals["x"][0, 0]), float(intervals["x"][1, 0])


def _improvement_vector(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Improvement in [%] of mean ``x`` over mean ``y``, shape ``(1,)`` (NaN for a 0 mean)."""
    base = np.mean(y)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.array([100.0 * (np.mean(x) - base) / np.abs(base)])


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

    Each group is resampled independently (rliable's ``StratifiedIndependentBootstrap``), as
    seeds of different conditions are unrelated.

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
    _, intervals = interval_estimates(
        {"x": [x[:, None], y[:, None]]}, _improvement_vector, seed, confidence, n_resamples
    )
    return float(intervals["x"][0, 0]), float(intervals["x"][1, 0])


def t_interval(
    scores: Sequence[float] | np.ndarray, confidence: float = CONFIDENCE
) -> tuple[float, float] | None:
    """Student-t confidence interval of the mean (``scipy.stats.t.interval``).

    Args:
        scores: Per-seed values, shape ``(n_seeds,)``.
        confidence: Confidence level in ``(0, 1)``.

    Returns:
        ``(low, high)`` in the units of ``scores``: ``mean ± t_{n-1} · s / sqrt(n)``; None
        for fewer than 2 values (no interval); ``(mean, mean)`` when all values are equal.
    """
    x = _as_scores(scores, allow_empty=True)
    if x.size < 2:
        return None
    mean = float(np.mean(x))
    if _is_constant(x):
        return mean, mean
    low, high = stats.t.interval(confidence, x.size - 1, loc=mean, scale=stats.sem(x))
    return float(low), float(high)


def _welch_se_df(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Standard error of ``mean(x) - mean(y)`` and its Welch–Satterthwaite degrees of
    freedom; both groups ``(n,)`` with ``n >= 2`` and not both constant."""
    vx, vy = np.var(x, ddof=1) / x.size, np.var(y, ddof=1) / y.size
    df = (vx + vy) ** 2 / (vx**2 / (x.size - 1) + vy**2 / (y.size - 1))
    return float(np.sqrt(vx + vy)), float(df)


def welch_interval(
    scores: Sequence[float] | np.ndarray,
    baseline: Sequence[float] | np.ndarray,
    confidence: float = CONFIDENCE,
) -> tuple[float, float] | None:
    """Welch confidence interval of the difference of means ``mean(scores) - mean(baseline)``
    (what ``scipy.stats.ttest_ind(equal_var=False).confidence_interval`` gives).

    Args:
        scores: Per-seed values of the condition, shape ``(n_seeds,)``.
        baseline: Per-seed values of the baseline, shape ``(n_baseline_seeds,)``.
        confidence: Confidence level in ``(0, 1)``.

    Returns:
        ``(low, high)`` in the units of the values; None when a group has fewer than 2
        values; ``(d, d)`` when both groups are constant.
    """
    x, y = _as_scores(scores, allow_empty=True), _as_scores(baseline, allow_empty=True)
    if x.size < 2 or y.size < 2:
        return None
    difference = float(np.mean(x) - np.mean(y))
    if _is_constant(x) and _is_constant(y):
        return difference, difference
    se, df = _welch_se_df(x, y)
    half = float(stats.t.ppf(0.5 + confidence / 2, df)) * se
    return difference - half, difference + half


def minimum_detectable_effect(
    scores: Sequence[float] | np.ndarray,
    baseline: Sequence[float] | np.ndarray,
    power: float = MDE_POWER,
    alpha: float = MDE_ALPHA,
) -> float | None:
    """Smallest true difference of means that a two-sided Welch test at ``alpha`` detects with
    probability ``power``, for these group sizes and spreads.

    Under a true difference ``delta`` Welch's statistic follows a noncentral t with the
    Welch–Satterthwaite ``df`` and noncentrality ``delta / se`` (``se`` the standard error of
    the difference); ``delta`` solves ``P(|T| > t_{1-alpha/2, df}) = power``, computed with
    ``scipy.stats.nct``. For equal sizes and spreads this is statsmodels' ``TTestIndPower``
    effect size times the standard deviation.

    Args:
        scores: Per-seed values of the condition, shape ``(n_seeds,)``.
        baseline: Per-seed values of the baseline, shape ``(n_baseline_seeds,)``.
        power: The test's power at the effect, in ``(alpha, 1)``.
        alpha: Two-sided significance level.

    Returns:
        The effect ``> 0`` in the units of the values; None when a group has fewer than 2
        values or both have zero spread (no spread to size it by).
    """
    x, y = _as_scores(scores, allow_empty=True), _as_scores(baseline, allow_empty=True)
    if x.size < 2 or y.size < 2 or (_is_constant(x) and _is_constant(y)):
        return None
    se, df = _welch_se_df(x, y)
    critical = float(stats.t.ppf(1 - alpha / 2, df))

    def shortfall(delta: float) -> float:
        nc = delta / se
        # The wrong-side tail is below alpha / 2 and vanishes as nc grows; scipy's nct gives
        # NaN for it far out (about 1e-12 and less), where it counts for nothing.
        wrong_side = float(np.nan_to_num(stats.nct.cdf(-critical, df, nc), nan=0.0))
        return float(stats.nct.sf(critical, df, nc)) + wrong_side - power

    high = se * (critical + float(stats.t.ppf(power, df)))  # the normal-theory guess
    while shortfall(high) < 0:
        high *= 2
    return float(optimize.brentq(shortfall, 0.0, high, xtol=1e-12 * high))


def improvement_interval(
    scores: Sequence[float] | np.ndarray,
    baseline: Sequence[float] | np.ndarray,
    seed: SeedLike,
    confidence: float = CONFIDENCE,
) -> tuple[float | None, float | None, str]:
    """The CI of the improvement in [%] that the leaderboard shows, and how it was made.

    Below ``SMALL_SAMPLE_SEEDS`` seeds in the smaller group, the Welch interval of the
    difference of means rescaled by the baseline's observed mean,
    ``100 · welch_interval / |mean(baseline)|`` (it excludes 0 exactly when Welch p < 1 -
    confidence; the baseline mean is held fixed as the reference of the percentage); from
    ``SMALL_SAMPLE_SEEDS`` on, rliable's stratified percentile bootstrap (:func:`improvement_ci`).

    Returns:
        ``(low, high, method)``, ``method`` ``"welch-t"`` or ``"percentile-bootstrap"``; the
        ends are None with one seed in a group (no interval) or a baseline mean of 0.
    """
    x, y = _as_scores(scores), _as_scores(baseline)
    small = min(x.size, y.size) < SMALL_SAMPLE_SEEDS
    method = "welch-t" if small else BOOTSTRAP_METHOD + "-bootstrap"
    base = float(np.mean(y))
    if x.size < 2 or y.size < 2 or base == 0.0:
        return None, None, method
    if small:
        interval = welch_interval(x, y, confidence)
        assert interval is not None  # both groups have two or more values
        return 100.0 * interval[0] / abs(base), 100.0 * interval[1] / abs(base), method
    low, high = improvement_ci(x, y, seed, confidence)
    return low, high, method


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


def holm_adjusted(p_values: Sequence[float | None]) -> list[float | None]:
    """Holm's step-down adjustment of a family of p-values (family-wise error at any level).

    The ``k``-th smallest of the ``m`` known p-values becomes ``max_{j<=k} min(1, (m - j + 1)
    p_(j))``; None and NaN entries are not in the family and stay None. (statsmodels'
    ``multipletests(method="holm")`` computes the same; it is not a dependency for five
    lines.)

    Args:
        p_values: The family's p-values in [0, 1], in any order.

    Returns:
        The adjusted p-values in the input's order, each in [0, 1] and >= its own.
    """
    known = [(p, i) for i, p in enumerate(p_values) if p is not None and not math.isnan(p)]
    adjusted: list[float | None] = [None] * len(p_values)
    running = 0.0
    for rank, (p, i) in enumerate(sorted(known)):
        running = max(running, min(1.0, (len(known) - rank) * p))
        adjusted[i] = running
    return adjusted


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

    rliable's ``probability_of_improvement`` for one task: the Mann–Whitney U statistic
    / (n m), i.e. exact over the ``n_seeds * n_baseline_seeds`` pairs.

    Args:
        scores: Per-seed scores of the condition ``X``, shape ``(n_seeds,)``.
        baseline: Per-seed scores of the baseline ``Y``, shape ``(n_baseline_seeds,)``.

    Returns:
        A probability in ``[0, 1]``; NaN when either group is empty.
    """
    x, y = _as_scores(scores, allow_empty=True), _as_scores(baseline, allow_empty=True)
    if x.size == 0 or y.size == 0:
        return math.nan
    return float(metrics.probability_of_improvement(x[:, None], y[:, None]))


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


def json_safe_fields(record: Any) -> dict[str, Any]:
    """A dataclass's fields as a JSON-safe dict: numpy scalars as Python numbers, NaN and
    ±inf as None."""
    out: dict[str, Any] = {}
    for field in dataclasses.fields(record):
        value = getattr(record, field.name)
        if isinstance(value, float | np.floating):
            value = float(value) if math.isfinite(value) else None
        elif isinstance(value, np.integer):
            value = int(value)
        out[field.name] = value
    return out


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
    iqm_ci_low: float | None
    """Lower end of the percentile bootstrap CI of the IQM [return]; None for one seed."""
    iqm_ci_high: float | None
    """Upper end of the percentile bootstrap CI of the IQM [return]; None for one seed."""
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
    mean_ci_low: float | None = None
    """Lower end of the Student-t 95 % CI of the mean [return]; None for one seed."""
    mean_ci_high: float | None = None
    """Upper end of the Student-t 95 % CI of the mean [return]; None for one seed."""
    improvement_ci_method: str | None = None
    """How the improvement's CI was made (:func:`improvement_interval`); None for the
    baseline."""
    difference: float | None = None
    """mean - baseline mean [return]; None for the baseline."""
    difference_ci_low: float | None = None
    """Lower end of the Welch 95 % CI of the difference [return]; None without an interval."""
    difference_ci_high: float | None = None
    """Upper end of the Welch 95 % CI of the difference [return]; None without an interval."""
    mde: float | None = None
    """Minimum detectable difference at 80 % power, two-sided alpha 0.05 (Welch) [return];
    None for the baseline or without spread."""
    mde_pct: float | None = None
    """``mde`` as % of the baseline's mean magnitude [%]."""

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict of all fields: Python ints/floats, NaN and ±inf turned into None."""
        return json_safe_fields(self)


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
    low, high = iqm_ci(x, seed) if x.size > 1 else (None, None)
    mean_ci = t_interval(x)
    comparison: dict[str, Any] = {}
    if baseline is not None:
        y = _as_scores(baseline)
        imp_low, imp_high, method = improvement_interval(x, y, seed)
        comparison = {
            "improvement_pct": improvement_percent(x, y),
            "improvement_ci_low": imp_low,
            "improvement_ci_high": imp_high,
            "welch_p": welch_p(x, y),
            "mann_whitney_p": mann_whitney_p(x, y),
            "prob_improvement": probability_of_improvement(x, y),
            "improvement_ci_method": method,
            **difference_fields(x, y),
        }
    return ConditionStats(
        n_seeds=int(x.size),
        mean=mean,
        std=std,
        iqm=iqm(x),
        iqm_ci_low=low,
        iqm_ci_high=high,
        **{k: comparison.get(k) for k in COMPARISON_FIELDS},
        mean_ci_low=mean_ci[0] if mean_ci else None,
        mean_ci_high=mean_ci[1] if mean_ci else None,
        **{k: v for k, v in comparison.items() if k not in COMPARISON_FIELDS},
    )


COMPARISON_FIELDS = (
    "improvement_pct",
    "improvement_ci_low",
    "improvement_ci_high",
    "welch_p",
    "mann_whitney_p",
    "prob_improvement",
)
"""The comparison fields of :class:`ConditionStats` without a default (None for the
baseline)."""


def difference_fields(x: np.ndarray, y: np.ndarray) -> dict[str, float | None]:
    """The difference of means with its Welch CI and the minimum detectable effect.

    Args:
        x: Per-seed values of the condition, shape ``(n,)``, ``n >= 1``.
        y: Per-seed values of the baseline, shape ``(m,)``, ``m >= 1``.

    Returns:
        ``difference``, ``difference_ci_low``, ``difference_ci_high``, ``mde`` (units of the
        values) and ``mde_pct`` (% of ``|mean(y)|``; None for a zero mean); None where
        :func:`welch_interval` or :func:`minimum_detectable_effect` give none.
    """
    interval = welch_interval(x, y)
    mde = minimum_detectable_effect(x, y)
    base = abs(float(np.mean(y)))
    return {
        "difference": float(np.mean(x) - np.mean(y)),
        "difference_ci_low": interval[0] if interval else None,
        "difference_ci_high": interval[1] if interval else None,
        "mde": mde,
        "mde_pct": 100.0 * mde / base if mde is not None and base > 0 else None,
    }


@dataclasses.dataclass(frozen=True)
class MeasureStats:
    """One measure of a (scenario, condition) over seeds (a leaderboard entry's measures that
    resolve, docs/design-notes.md): Student-t CI of the mean, and against the baseline the
    Welch CI of the difference, Welch's p and the minimum detectable effect."""

    n: int
    """Seeds with a value (a seed without one, e.g. no episode in the range, is left out)."""
    n_missing: int
    """Seeds without a value."""
    mean: float | None
    """Mean over the seeds with a value [units of the measure]; None without any."""
    std: float | None
    """Sample standard deviation (``ddof=1``); None below 2 values."""
    ci_low: float | None
    """Lower end of the Student-t 95 % CI of the mean; None below 2 values."""
    ci_high: float | None
    """Upper end of the Student-t 95 % CI of the mean; None below 2 values."""
    difference: float | None = None
    """mean - baseline mean; None for the baseline or without values."""
    difference_ci_low: float | None = None
    """Lower end of the Welch 95 % CI of the difference."""
    difference_ci_high: float | None = None
    """Upper end of the Welch 95 % CI of the difference."""
    difference_pct: float | None = None
    """``100 · difference / |baseline mean|`` [%]."""
    welch_p: float | None = None
    """Two-sided Welch t-test p-value against the baseline."""
    mde: float | None = None
    """Minimum detectable difference at 80 % power, two-sided alpha 0.05 (Welch)."""
    mde_pct: float | None = None
    """``mde`` as % of the baseline's mean magnitude [%]."""

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict of all fields (non-finite values as None)."""
        return json_safe_fields(self)


def summarize_measure(
    values: Sequence[float | None], baseline: Sequence[float | None] | None = None
) -> MeasureStats:
    """Bundles the statistics of one measure over seeds.

    Args:
        values: Per seed, the measure or None (left out), shape ``(n_seeds,)``.
        baseline: The baseline's per-seed values alike, or None when ``values`` are the
            baseline's own (the comparison fields stay None).

    Returns:
        The measure's :class:`MeasureStats`.
    """
    x = np.asarray([v for v in values if v is not None], dtype=float)
    interval = t_interval(x)
    fields: dict[str, Any] = {
        "n": int(x.size),
        "n_missing": len(values) - int(x.size),
        "mean": float(np.mean(x)) if x.size else None,
        "std": float(np.std(x, ddof=1)) if x.size > 1 else None,
        "ci_low": interval[0] if interval else None,
        "ci_high": interval[1] if interval else None,
    }
    if baseline is not None:
        y = np.asarray([v for v in baseline if v is not None], dtype=float)
        if x.size and y.size:
            fields.update(difference_fields(x, y))
            base = float(np.mean(y))
            fields["difference_pct"] = improvement_percent(x, y) if base != 0 else None
            fields["welch_p"] = welch_p(x, y)
    return MeasureStats(**fields)


def iqm_curve(
    scores: np.ndarray,
    seed: SeedLike,
    confidence: float = 0.95,
    n_resamples: int = 500,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """IQM over seeds at each point of a learning curve, with its stratified bootstrap CI.

    rliable's sample-efficiency curve for one task: seeds are resampled as a whole (one draw
    of seeds for every point), so the band is a CI of the curve, not of each point alone.

    Args:
        scores: Score per seed and point, shape ``(n_seeds, n_points)``; a column with a NaN
            (some seed has no value there yet) gives NaN at that point.
        seed: Seed (or generator) of the resampling.
        confidence: Confidence level in ``(0, 1)``.
        n_resamples: Number of bootstrap resamples.

    Returns:
        ``(iqm, low, high)``, each of shape ``(n_points,)``. With one seed the band collapses
        onto the curve.
    """
    matrix = np.asarray(scores, dtype=float)
    if matrix.ndim != 2 or matrix.shape[0] == 0:
        raise ValueError(f"scores must have shape (n_seeds, n_points), got {matrix.shape}")
    point = np.full(matrix.shape[1], np.nan)
    low, high = point.copy(), point.copy()
    complete = ~np.isnan(matrix).any(axis=0)
    if not complete.any():
        return point, low, high
    values = matrix[:, complete]  # (n_seeds, n_complete)
    point[complete] = trimmed_mean_along_first_axis(values)
    if matrix.shape[0] < 2:
        low[complete], high[complete] = point[complete], point[complete]
        return point, low, high

    def per_point(s: np.ndarray) -> np.ndarray:  # s: (n_seeds, 1, n_complete)
        return trimmed_mean_along_first_axis(s[:, 0, :])

    _, intervals = interval_estimates(
        {"x": values[:, None, :]}, per_point, seed, confidence, n_resamples
    )
    low[complete], high[complete] = intervals["x"][0], intervals["x"][1]
    return point, low, high
