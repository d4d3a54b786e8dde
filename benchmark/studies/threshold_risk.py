"""How often a reward threshold misjudges a build: predictive Student-t probabilities.

A regression test averages the returns of k test seeds of a condition; its threshold came
from a calibration of n other seeds, with mean m and standard deviation s (ddof 1). Where a
seed's return is normal, ``(mean_k - m) / (s sqrt(1/k + 1/n))`` follows Student's t with
n - 1 degrees of freedom: the predictive law of a new k-seed mean, which carries the
calibration's own uncertainty (a 10-seed calibration is not the truth). Each probability
here is the posterior predictive one given the calibration (normal seeds, the Jeffreys
prior on mean and log std). For a minimum placed at :func:`predictive_lower_bound` it is
also a frequency: over a calibration followed by a test run, the test falls below the
minimum with exactly that probability.

- A threshold's false failure: a working build's k-seed mean falls below it.
- A feedback threshold's blind spot: a build whose expert never acts trains plain SAC, and
  its k-seed mean (plain SAC's law, calibrated beside it) lands at or above the threshold.
- An ordering's false failure: the better condition's k-seed mean is not above the worse
  one's; the difference's predictive law is a t with Welch–Satterthwaite degrees of freedom.

Returns are in the env's reward units throughout; probabilities in [0, 1].
"""

from __future__ import annotations

import math

from scipy import stats

MAX_TEST_SEEDS = 1000  # seeds_to_separate gives up beyond this many test seeds


def predictive_scale(std: float, calibration_seeds: int, test_seeds: int) -> float:
    """``s sqrt(1/k + 1/n)``: the scale of a new k-seed mean's deviation from the
    calibration's n-seed mean.

    Args:
        std: The calibration's per-seed standard deviation (ddof 1), >= 0.
        calibration_seeds: n, >= 2.
        test_seeds: k, >= 1.
    """
    return std * math.sqrt(1.0 / test_seeds + 1.0 / calibration_seeds)


def probability_below(
    threshold: float, mean: float, std: float, calibration_seeds: int, test_seeds: int
) -> float:
    """Probability that a new ``test_seeds``-seed mean lies below ``threshold``.

    Args:
        threshold: The minimum mean return.
        mean: The calibration's mean return.
        std: The calibration's per-seed standard deviation (ddof 1), >= 0.
        calibration_seeds: n, >= 2 (the t's degrees of freedom are n - 1).
        test_seeds: k, >= 1.
    """
    scale = predictive_scale(std, calibration_seeds, test_seeds)
    if scale == 0.0:
        return 1.0 if threshold > mean else 0.0
    return float(stats.t.cdf((threshold - mean) / scale, calibration_seeds - 1))


def predictive_lower_bound(
    mean: float, std: float, calibration_seeds: int, test_seeds: int, probability: float
) -> float:
    """The threshold a new k-seed mean falls below with the given probability:
    ``m - t_{n-1}(1 - probability) s sqrt(1/k + 1/n)``.

    Args:
        mean: The calibration's mean return.
        std: The calibration's per-seed standard deviation (ddof 1), >= 0.
        calibration_seeds: n, >= 2.
        test_seeds: k, >= 1.
        probability: The false-failure probability the threshold is placed at, in (0, 0.5).
    """
    quantile = float(stats.t.ppf(1.0 - probability, calibration_seeds - 1))
    return mean - quantile * predictive_scale(std, calibration_seeds, test_seeds)


def ordering_failure_probability(
    better_mean: float,
    better_std: float,
    worse_mean: float,
    worse_std: float,
    calibration_seeds: int,
    better_test_seeds: int,
    worse_test_seeds: int,
) -> float:
    """Probability that a test's mean of the better condition (over ``better_test_seeds``
    seeds) is not above that of the worse one, from both conditions' calibration (n seeds
    each).

    The difference of the two new means deviates from the calibrated difference with
    variance ``s_b² (1/k_b + 1/n) + s_w² (1/k_w + 1/n)``; its t has the Welch–Satterthwaite
    degrees of freedom of those two terms.

    Args:
        better_mean: The better condition's calibrated mean return.
        better_std: Its per-seed standard deviation (ddof 1), >= 0.
        worse_mean: The worse condition's calibrated mean return.
        worse_std: Its per-seed standard deviation (ddof 1), >= 0.
        calibration_seeds: n, >= 2.
        better_test_seeds: k_b, >= 1.
        worse_test_seeds: k_w, >= 1.
    """
    gap = better_mean - worse_mean
    terms = [
        predictive_scale(better_std, calibration_seeds, better_test_seeds) ** 2,
        predictive_scale(worse_std, calibration_seeds, worse_test_seeds) ** 2,
    ]
    variance = sum(terms)
    if variance == 0.0:
        return 0.0 if gap > 0.0 else 1.0
    df = variance**2 / sum(term**2 / (calibration_seeds - 1) for term in terms)
    return float(stats.t.cdf(-gap / math.sqrt(variance), df))


def seeds_to_separate(
    mean: float,
    std: float,
    baseline_mean: float,
    baseline_std: float,
    calibration_seeds: int,
    false_failure: float,
    expert_disabled_pass: float,
) -> int | float:
    """The fewest test seeds k at which a feedback threshold placed at ``false_failure``
    (:func:`predictive_lower_bound`) lets a build whose expert never acts (plain SAC's
    calibrated law) pass with probability at most ``expert_disabled_pass``; ``math.inf``
    where no k up to ``MAX_TEST_SEEDS`` does (more calibration seeds are needed then, since
    1/n stays in the bounds however many test seeds there are).

    Args:
        mean: The feedback condition's calibrated mean return.
        std: Its per-seed standard deviation (ddof 1).
        baseline_mean: Plain SAC's calibrated mean return.
        baseline_std: Plain SAC's per-seed standard deviation (ddof 1).
        calibration_seeds: n of both calibrations, >= 2.
        false_failure: Probability in (0, 0.5) the threshold is placed at.
        expert_disabled_pass: The largest acceptable probability that the disabled build
            passes, in (0, 1).
    """
    for k in range(1, MAX_TEST_SEEDS + 1):
        threshold = predictive_lower_bound(mean, std, calibration_seeds, k, false_failure)
        passes = 1.0 - probability_below(
            threshold, baseline_mean, baseline_std, calibration_seeds, k
        )
        if passes <= expert_disabled_pass:
            return k
    return math.inf


def seeds_above(
    mean: float, std: float, calibration_seeds: int, floor: float, false_failure: float
) -> int | float:
    """The fewest test seeds k at which the minimum placed at ``false_failure``
    (:func:`predictive_lower_bound`) lies above ``floor`` (the random policy's return);
    ``math.inf`` where no k up to ``MAX_TEST_SEEDS`` does.

    Args:
        mean: The condition's calibrated mean return.
        std: Its per-seed standard deviation (ddof 1).
        calibration_seeds: n, >= 2.
        floor: The return the minimum must exceed.
        false_failure: Probability in (0, 0.5) the minimum is placed at.
    """
    for k in range(1, MAX_TEST_SEEDS + 1):
        if predictive_lower_bound(mean, std, calibration_seeds, k, false_failure) > floor:
            return k
    return math.inf
