"""The predictive probabilities of ``hfbench.studies.threshold_risk``: on hand-computed
inputs, and against simulated calibrations followed by simulated test runs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from hfbench.studies import threshold_risk


def test_the_scale_counts_both_the_test_and_the_calibration_seeds():
    assert threshold_risk.predictive_scale(10.0, 20, 5) == pytest.approx(10.0 * math.sqrt(0.25))


def test_a_threshold_at_the_lower_bound_fails_with_its_probability():
    minimum = threshold_risk.predictive_lower_bound(100.0, 30.0, 10, 4, 0.002)
    expected = 100.0 - stats.t.ppf(0.998, 9) * 30.0 * math.sqrt(1 / 4 + 1 / 10)
    assert minimum == pytest.approx(expected)
    assert threshold_risk.probability_below(minimum, 100.0, 30.0, 10, 4) == pytest.approx(0.002)
    assert threshold_risk.probability_below(101.0, 100.0, 0.0, 10, 4) == 1.0
    assert threshold_risk.probability_below(99.0, 100.0, 0.0, 10, 4) == 0.0


def test_the_predictive_probability_is_what_calibrating_then_testing_gives():
    """Draw a calibration of n seeds, place the minimum, draw a test of k seeds: the share
    of test runs below their minimum is the stated probability, and treating the
    calibration as exact (the normal quantile, 1/n left out) fails several times as often."""
    rng = np.random.default_rng(0)
    n, k, trials, risk = 10, 2, 200_000, 0.01
    calibration = rng.normal(50.0, 20.0, size=(trials, n))
    test_means = rng.normal(50.0, 20.0, size=(trials, k)).mean(axis=1)
    mean, std = calibration.mean(axis=1), calibration.std(axis=1, ddof=1)
    quantile = stats.t.ppf(1 - risk, n - 1)
    predictive = mean - quantile * std * math.sqrt(1 / k + 1 / n)
    exact = mean - stats.norm.ppf(1 - risk) * std / math.sqrt(k)
    assert np.mean(test_means < predictive) == pytest.approx(risk, rel=0.1)
    assert np.mean(test_means < exact) > 2.5 * risk


def _posterior_test_means(
    rng: np.random.Generator, calibration: np.ndarray, k: int, draws: int
) -> np.ndarray:
    """k-seed test means drawn from the posterior predictive of normal seeds given a
    calibration (Jeffreys prior: sigma² ~ (n-1) s² / chi²_{n-1}, mu ~ N(m, sigma²/n))."""
    n = calibration.size
    sigma = calibration.std(ddof=1) * np.sqrt((n - 1) / rng.chisquare(n - 1, draws))
    mu = rng.normal(calibration.mean(), sigma / np.sqrt(n))
    return rng.normal(mu, sigma / np.sqrt(k))


def test_the_ordering_probability_is_the_posterior_predictive_one():
    """Given one calibration, the chance that the test's better mean is not above its worse
    one, over what the calibration leaves unknown; Welch–Satterthwaite's t approximates it."""
    rng = np.random.default_rng(1)
    better = rng.normal(60.0, 30.0, size=10)
    worse = rng.normal(20.0, 5.0, size=10)
    draws = 400_000
    fails = np.mean(
        _posterior_test_means(rng, better, 3, draws) <= _posterior_test_means(rng, worse, 3, draws)
    )
    stated = threshold_risk.ordering_failure_probability(
        better.mean(), better.std(ddof=1), worse.mean(), worse.std(ddof=1), 10, 3, 3
    )
    assert stated == pytest.approx(fails, rel=0.1)
    assert threshold_risk.ordering_failure_probability(2.0, 0.0, 1.0, 0.0, 10, 3, 3) == 0.0


def test_the_threshold_probability_is_also_the_posterior_predictive_one():
    rng = np.random.default_rng(2)
    calibration = rng.normal(25.0, 2.0, size=20)
    stated = threshold_risk.probability_below(
        27.0, calibration.mean(), calibration.std(ddof=1), 20, 4
    )
    drawn = np.mean(_posterior_test_means(rng, calibration, 4, 400_000) < 27.0)
    assert stated == pytest.approx(drawn, rel=0.02)


def test_seeds_to_separate_is_the_fewest_that_do():
    sample = (146.9, 52.6, 25.2, 1.7, 20, 0.001, 0.01)
    k = threshold_risk.seeds_to_separate(*sample)

    def disabled_passes(seeds: int) -> float:
        minimum = threshold_risk.predictive_lower_bound(146.9, 52.6, 20, seeds, 0.001)
        return 1.0 - threshold_risk.probability_below(minimum, 25.2, 1.7, 20, seeds)

    assert disabled_passes(k) <= 0.01 < disabled_passes(k - 1)
    # A lead too small for the calibration's 1/n: no number of test seeds separates.
    assert threshold_risk.seeds_to_separate(60.0, 50.0, 50.0, 20.0, 5, 0.001, 0.01) == math.inf


def test_seeds_above_is_the_fewest_whose_minimum_clears_the_floor():
    k = threshold_risk.seeds_above(-61.0, 13.5, 20, -83.0, 0.001)
    assert threshold_risk.predictive_lower_bound(-61.0, 13.5, 20, k, 0.001) > -83.0
    assert threshold_risk.predictive_lower_bound(-61.0, 13.5, 20, k - 1, 0.001) <= -83.0
    assert threshold_risk.seeds_above(-80.0, 13.5, 20, -83.0, 0.001) == math.inf
