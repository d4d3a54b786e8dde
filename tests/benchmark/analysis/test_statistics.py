"""Statistics on hand-computed inputs (STYLE.md, test layer (e))."""

from __future__ import annotations

import dataclasses
import json
import math
import warnings

import numpy as np
import pytest
from scipy import stats

from hfbench.analysis.statistics import (
    ConditionStats,
    difference_fields,
    first_success_episode,
    holm_adjusted,
    improvement_ci,
    improvement_interval,
    improvement_percent,
    iqm,
    iqm_ci,
    mann_whitney_p,
    mean_std,
    median_or_none,
    minimum_detectable_effect,
    probability_of_improvement,
    summarize,
    summarize_measure,
    t_interval,
    welch_interval,
    welch_p,
)

SPREAD = np.array([10.0, 12.0, 9.0, 15.0, 11.0, 14.0, 8.0, 13.0])
BASELINE = np.array([9.0, 10.0, 8.5, 11.0, 10.5])


# --- mean / std / IQM -----------------------------------------------------------------


def test_mean_std_known_values() -> None:
    mean, std = mean_std([1.0, 2.0, 3.0, 4.0])
    assert mean == pytest.approx(2.5)
    # sum of squared deviations 5, over n - 1 = 3
    assert std == pytest.approx(math.sqrt(5.0 / 3.0))


def test_mean_std_one_seed_has_zero_std() -> None:
    assert mean_std([7.0]) == (7.0, 0.0)


def test_mean_std_rejects_empty() -> None:
    with pytest.raises(ValueError, match="at least one"):
        mean_std([])


def test_iqm_of_one_to_eight_is_mean_of_middle_four() -> None:
    assert iqm(np.arange(1, 9)) == pytest.approx(4.5)


def test_iqm_ignores_outliers_and_order() -> None:
    # sorted: -50 1 | 2 3 4 5 | 6 100  -> middle four average to 3.5
    assert iqm([100.0, 1.0, 2.0, 3.0, -50.0, 4.0, 5.0, 6.0]) == pytest.approx(3.5)


def test_iqm_flattens_input() -> None:
    assert iqm(np.arange(1, 9).reshape(2, 4)) == pytest.approx(4.5)


# --- IQM bootstrap CI -----------------------------------------------------------------


def test_iqm_ci_contains_point_and_is_reproducible() -> None:
    low, high = iqm_ci(SPREAD, seed=0)
    assert low < iqm(SPREAD) < high
    assert iqm_ci(SPREAD, seed=0) == (low, high)


def test_iqm_ci_differs_across_seeds() -> None:
    assert iqm_ci(SPREAD, seed=0) != iqm_ci(SPREAD, seed=1)


def test_iqm_ci_accepts_generator() -> None:
    from_int = iqm_ci(SPREAD, seed=3)
    from_generator = iqm_ci(SPREAD, seed=np.random.default_rng(3))
    assert from_generator == from_int


def test_iqm_ci_two_seeds_hand_computed() -> None:
    # For n = 2 nothing is trimmed, so a resample's IQM is its mean: 0, 0.5 or 1 with
    # probabilities 1/4, 1/2, 1/4. The 2.5 % and 97.5 % percentiles are therefore 0 and 1.
    assert iqm_ci([0.0, 1.0], seed=0) == (0.0, 1.0)


def test_iqm_ci_narrower_at_lower_confidence() -> None:
    low95, high95 = iqm_ci(SPREAD, seed=0, confidence=0.95)
    low50, high50 = iqm_ci(SPREAD, seed=0, confidence=0.5)
    assert high50 - low50 < high95 - low95


@pytest.mark.parametrize("scores", [[5.0], [3.0, 3.0, 3.0]])
def test_iqm_ci_degenerate_returns_point_without_warning(scores: list[float]) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert iqm_ci(scores, seed=0) == (scores[0], scores[0])


# --- improvement ----------------------------------------------------------------------


def test_improvement_percent_known_means() -> None:
    assert improvement_percent([150.0, 150.0], [100.0, 100.0]) == pytest.approx(50.0)
    assert improvement_percent([50.0], [100.0, 100.0]) == pytest.approx(-50.0)


def test_improvement_percent_negative_baseline_uses_absolute_value() -> None:
    # -50 is better than -100: +50 / |-100| = +50 %
    assert improvement_percent([-50.0], [-100.0]) == pytest.approx(50.0)


def test_improvement_percent_zero_baseline_is_nan() -> None:
    assert math.isnan(improvement_percent([1.0, 2.0], [-1.0, 1.0]))


def test_improvement_ci_hand_computed() -> None:
    # Constant baseline mean 100; resampled means of [100, 200] are 100, 150 or 200,
    # so the improvement takes 0, 50 or 100 % and the 95 % percentile CI is (0, 100).
    assert improvement_ci([100.0, 200.0], [100.0, 100.0], seed=0) == (0.0, 100.0)


def test_improvement_ci_contains_point_reproducible_and_seed_dependent() -> None:
    low, high = improvement_ci(SPREAD, BASELINE, seed=0)
    assert low < improvement_percent(SPREAD, BASELINE) < high
    assert improvement_ci(SPREAD, BASELINE, seed=0) == (low, high)
    assert improvement_ci(SPREAD, BASELINE, seed=1) != (low, high)


def test_improvement_ci_unequal_group_sizes() -> None:
    # Stratified (paired=False): groups of different sizes must be accepted.
    low, high = improvement_ci(SPREAD[:3], BASELINE, seed=0)
    assert low <= improvement_percent(SPREAD[:3], BASELINE) <= high


@pytest.mark.parametrize(
    ("scores", "baseline"),
    [([150.0], [100.0, 120.0]), ([150.0, 160.0], [100.0]), ([150.0, 150.0], [100.0, 100.0])],
)
def test_improvement_ci_degenerate_returns_point(
    scores: list[float], baseline: list[float]
) -> None:
    point = improvement_percent(scores, baseline)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert improvement_ci(scores, baseline, seed=0) == (point, point)


# --- tests of difference --------------------------------------------------------------


def test_welch_p_hand_computed() -> None:
    # x = [1, 2, 3], y = [4, 5, 6]: both variances 1, so t = -3 / sqrt(2/3) and
    # the Welch–Satterthwaite df is (2/3)^2 / (2 * (1/3)^2 / 2) = 4.
    expected = 2.0 * stats.t.sf(3.0 / math.sqrt(2.0 / 3.0), df=4)
    assert welch_p([1.0, 2.0, 3.0], [4.0, 5.0, 6.0]) == pytest.approx(expected)


def test_welch_p_matches_scipy() -> None:
    expected = stats.ttest_ind(SPREAD, BASELINE, equal_var=False).pvalue
    assert welch_p(SPREAD, BASELINE) == pytest.approx(expected)
    # and differs from Student's pooled-variance test on these unequal spreads
    pooled = stats.ttest_ind(SPREAD, BASELINE, equal_var=True).pvalue
    assert welch_p(SPREAD, BASELINE) != pytest.approx(pooled)


@pytest.mark.parametrize(
    ("scores", "baseline"),
    [([1.0], [1.0, 2.0]), ([1.0, 2.0], [3.0]), ([2.0, 2.0], [5.0, 5.0]), ([], [1.0, 2.0])],
)
def test_welch_p_nan_cases(scores: list[float], baseline: list[float]) -> None:
    assert math.isnan(welch_p(scores, baseline))


def test_mann_whitney_p_hand_computed() -> None:
    # Complete separation of 3 vs 3: U = 0, exact two-sided p = 2 / C(6, 3) = 0.1.
    assert mann_whitney_p([1.0, 2.0, 3.0], [4.0, 5.0, 6.0]) == pytest.approx(0.1)


def test_mann_whitney_p_matches_scipy() -> None:
    expected = stats.mannwhitneyu(SPREAD, BASELINE, alternative="two-sided").pvalue
    assert mann_whitney_p(SPREAD, BASELINE) == pytest.approx(expected)


def test_mann_whitney_p_empty_is_nan() -> None:
    assert math.isnan(mann_whitney_p([], [1.0]))
    assert math.isnan(mann_whitney_p([1.0], []))


# --- probability of improvement -------------------------------------------------------


def test_probability_of_improvement_counts_ties_half() -> None:
    # x = 1: 0 wins; x = 2: 3 ties; x = 3: 3 wins  -> (0 + 0.5 * 3 + 3) / 9
    assert probability_of_improvement([1.0, 2.0, 3.0], [2.0, 2.0, 2.0]) == pytest.approx(
        (0.0 + 0.5 * 3 + 3.0) / 9.0
    )


def test_probability_of_improvement_asymmetric_example() -> None:
    # x = 3 vs [1, 3, 5]: win, tie, loss; x = 4: win, win, loss  -> 3.5 / 6
    assert probability_of_improvement([3.0, 4.0], [1.0, 3.0, 5.0]) == pytest.approx(3.5 / 6.0)
    assert probability_of_improvement([1.0, 3.0, 5.0], [3.0, 4.0]) == pytest.approx(2.5 / 6.0)


def test_probability_of_improvement_equals_normalised_u() -> None:
    u = stats.mannwhitneyu(SPREAD, BASELINE).statistic
    expected = u / (SPREAD.size * BASELINE.size)
    assert probability_of_improvement(SPREAD, BASELINE) == pytest.approx(expected)


def test_probability_of_improvement_empty_is_nan() -> None:
    assert math.isnan(probability_of_improvement([], [1.0]))


# --- sample efficiency ----------------------------------------------------------------


def test_first_success_episode_is_one_based() -> None:
    assert first_success_episode([False, False, True, True]) == 3
    assert first_success_episode([True]) == 1
    assert first_success_episode(np.array([False, True])) == 2


def test_first_success_episode_none_without_success() -> None:
    assert first_success_episode([False, False]) is None
    assert first_success_episode([]) is None


def test_median_or_none() -> None:
    assert median_or_none([None, 3, 1, None, 10]) == 3.0
    assert median_or_none([2, 4]) == 3.0
    assert median_or_none([None, None]) is None
    assert median_or_none([]) is None


# --- summary --------------------------------------------------------------------------


def test_summarize_bundles_all_statistics() -> None:
    result = summarize(SPREAD, BASELINE, seed=0)
    mean, std = mean_std(SPREAD)
    mean_ci = t_interval(SPREAD)
    assert mean_ci is not None
    improvement_low, improvement_high, method = improvement_interval(SPREAD, BASELINE, 0)
    assert method == "welch-t"  # 8 and 5 seeds: below SMALL_SAMPLE_SEEDS
    assert result == ConditionStats(
        n_seeds=8,
        mean=mean,
        std=std,
        iqm=iqm(SPREAD),
        iqm_ci_low=iqm_ci(SPREAD, 0)[0],
        iqm_ci_high=iqm_ci(SPREAD, 0)[1],
        improvement_pct=improvement_percent(SPREAD, BASELINE),
        improvement_ci_low=improvement_low,
        improvement_ci_high=improvement_high,
        welch_p=welch_p(SPREAD, BASELINE),
        mann_whitney_p=mann_whitney_p(SPREAD, BASELINE),
        prob_improvement=probability_of_improvement(SPREAD, BASELINE),
        mean_ci_low=mean_ci[0],
        mean_ci_high=mean_ci[1],
        improvement_ci_method=method,
        **difference_fields(SPREAD, BASELINE),
    )
    assert result.mean == pytest.approx(11.5)
    assert result.difference == pytest.approx(11.5 - 9.8)


def test_summarize_baseline_itself_has_no_comparison() -> None:
    result = summarize(BASELINE, None, seed=0)
    assert result.n_seeds == 5
    assert result.mean == pytest.approx(9.8)
    comparison = (
        result.improvement_pct,
        result.improvement_ci_low,
        result.improvement_ci_high,
        result.welch_p,
        result.mann_whitney_p,
        result.prob_improvement,
    )
    assert comparison == (None,) * 6


def test_condition_stats_is_frozen() -> None:
    result = summarize(BASELINE, None, seed=0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.mean = 0.0  # type: ignore[misc]


def test_to_dict_is_json_safe_with_nan_as_none() -> None:
    # One seed each: std 0, Welch p NaN; baseline mean 0 makes the improvement NaN.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = summarize([2.0], [0.0], seed=0)
    as_dict = result.to_dict()
    assert json.loads(json.dumps(as_dict, allow_nan=False)) == as_dict
    assert as_dict["improvement_pct"] is None
    assert as_dict["improvement_ci_low"] is None
    assert as_dict["welch_p"] is None
    # One seed: no interval anywhere, never a point posing as one.
    assert as_dict["iqm_ci_low"] is None and as_dict["iqm_ci_high"] is None
    assert as_dict["mean_ci_low"] is None and as_dict["mean_ci_high"] is None
    assert as_dict["difference_ci_low"] is None and as_dict["mde"] is None
    assert as_dict["prob_improvement"] == 1.0
    assert as_dict["n_seeds"] == 1
    assert set(as_dict) == {f.name for f in dataclasses.fields(ConditionStats)}


# --- small-sample intervals and the minimum detectable effect -------------------------

# Hand-made samples: five seeds against four, unequal spreads.
FIVE = np.array([412.0, 655.0, 388.0, 701.0, 530.0])
FOUR = np.array([402.0, 371.0, 455.0, 380.0])


def test_t_interval_matches_scipy_and_a_hand_computed_case() -> None:
    low, high = t_interval(FIVE)  # type: ignore[misc]
    sem = np.std(FIVE, ddof=1) / np.sqrt(5)
    expected = stats.t.interval(0.95, 4, loc=FIVE.mean(), scale=stats.sem(FIVE))
    assert (low, high) == pytest.approx(expected, rel=1e-12)
    assert high - FIVE.mean() == pytest.approx(stats.t.ppf(0.975, 4) * sem)
    # [1, 2, 3]: mean 2, s = 1, t_{0.975, 2} = 4.302653: 2 ± 4.302653 / sqrt(3).
    assert t_interval([1.0, 2.0, 3.0]) == pytest.approx((2 - 2.484138, 2 + 2.484138), abs=1e-6)


def test_t_interval_is_none_for_one_seed_and_a_point_for_equal_values() -> None:
    assert t_interval([8.3]) is None
    assert t_interval([]) is None
    assert t_interval([4.0, 4.0, 4.0]) == (4.0, 4.0)


def test_welch_interval_matches_scipy() -> None:
    expected = stats.ttest_ind(FIVE, FOUR, equal_var=False).confidence_interval(0.95)
    assert welch_interval(FIVE, FOUR) == pytest.approx((expected.low, expected.high), rel=1e-12)
    assert welch_interval([1.0], FOUR) is None


def test_improvement_interval_below_ten_seeds_is_welch_and_agrees_with_welch_p() -> None:
    low, high, method = improvement_interval(FIVE, FOUR, seed=0)
    assert method == "welch-t"
    w_low, w_high = welch_interval(FIVE, FOUR)  # type: ignore[misc]
    base = FOUR.mean()
    assert (low, high) == pytest.approx((100 * w_low / base, 100 * w_high / base))
    # The interval excludes 0 exactly when Welch's p is below 0.05.
    for shift in (0.0, 50.0, 150.0, 400.0):
        lo, hi, _ = improvement_interval(FIVE + shift, FOUR, seed=0)
        assert (lo > 0 or hi < 0) == (welch_p(FIVE + shift, FOUR) < 0.05)


def test_improvement_interval_from_ten_seeds_is_rliables_bootstrap() -> None:
    x, y = np.arange(10.0) + 5, np.arange(10.0) + 3
    low, high, method = improvement_interval(x, y, seed=0)
    assert method == "percentile-bootstrap"
    assert (low, high) == improvement_ci(x, y, 0)


def test_improvement_interval_is_none_with_one_seed() -> None:
    assert improvement_interval([8.3], FOUR, seed=0)[:2] == (None, None)
    assert improvement_interval(FIVE, [8.3], seed=0)[:2] == (None, None)


def test_mde_of_equal_groups_is_statsmodels_effect_size_times_the_std() -> None:
    # statsmodels' TTestIndPower().solve_power(nobs1=n, ratio=1, alpha=0.05, power=0.8):
    # 2.024440 (n = 5) and 1.324947 (n = 10) standard deviations (statsmodels 0.15.0).
    for n, d in ((5, 2.024440), (10, 1.324947)):
        x = np.arange(float(n))
        std = float(np.std(x, ddof=1))
        assert minimum_detectable_effect(x, x + 7.0) == pytest.approx(d * std, rel=1e-5)


def test_mde_has_the_power_it_claims() -> None:
    mde = minimum_detectable_effect(FIVE, FOUR)
    assert mde is not None
    se = math.sqrt(np.var(FIVE, ddof=1) / 5 + np.var(FOUR, ddof=1) / 4)
    df = stats.ttest_ind(FIVE, FOUR, equal_var=False).df
    critical = stats.t.ppf(0.975, df)
    power = stats.nct.sf(critical, df, mde / se) + stats.nct.cdf(-critical, df, mde / se)
    assert power == pytest.approx(0.8, abs=1e-9)


def test_mde_is_none_without_two_seeds_or_spread() -> None:
    assert minimum_detectable_effect([1.0], FOUR) is None
    assert minimum_detectable_effect([2.0, 2.0], [3.0, 3.0]) is None


def test_difference_fields_state_the_mde_in_return_and_percent() -> None:
    fields = difference_fields(FIVE, FOUR)
    assert fields["difference"] == pytest.approx(FIVE.mean() - FOUR.mean())
    assert fields["mde_pct"] == pytest.approx(100 * fields["mde"] / FOUR.mean())  # type: ignore[operator]


def test_summarize_measure_leaves_out_missing_seeds_and_compares_with_welch() -> None:
    result = summarize_measure([412.0, None, 655.0, 388.0, 701.0, 530.0], list(FOUR))
    assert (result.n, result.n_missing) == (5, 1)
    assert result.mean == pytest.approx(FIVE.mean())
    assert (result.ci_low, result.ci_high) == pytest.approx(t_interval(FIVE))
    assert result.welch_p == pytest.approx(welch_p(FIVE, FOUR))
    assert (result.difference_ci_low, result.difference_ci_high) == pytest.approx(
        welch_interval(FIVE, FOUR)
    )
    alone = summarize_measure([8.3])
    assert (alone.mean, alone.ci_low, alone.ci_high, alone.difference) == (8.3, None, None, None)
    assert summarize_measure([None, None]).mean is None


def test_holm_adjusts_a_family_step_down() -> None:
    # m = 3: sorted 0.01, 0.02, 0.04 -> 0.03, max(0.03, 0.04), max(0.04, 0.04)
    assert holm_adjusted([0.04, 0.01, 0.02]) == pytest.approx([0.04, 0.03, 0.04])
    assert holm_adjusted([0.5, 0.9]) == [1.0, 1.0]  # capped at 1
    assert holm_adjusted([None, 0.01, float("nan")]) == [None, 0.01, None]
    assert holm_adjusted([]) == []
