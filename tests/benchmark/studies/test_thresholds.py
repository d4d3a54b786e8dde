"""The thresholds' measurement rules (``hfbench.studies.thresholds.budget_text``), on given
returns."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from hfbench.protocol.conditions import HEAD_DISCRETE, SAC, STEER_DISCRETE
from hfbench.studies.thresholds import (
    Budget,
    budget_text,
    ordering_gap_in_standard_errors,
    seeds_to_separate,
)

BUDGET = Budget(
    scenario="curvy_loop",
    obs="truth",
    steps=6000,
    feedback_steps=5000,
    conditions=(SAC.name, STEER_DISCRETE.name, HEAD_DISCRETE.name),
    test_seeds=4,
    ci_conditions=(SAC.name, STEER_DISCRETE.name),
)


def measured(sac, steer, head, random_return=-90.0):
    returns = {SAC.name: sac, STEER_DISCRETE.name: steer, HEAD_DISCRETE.name: head}
    return tomllib.loads(budget_text(BUDGET, returns, random_return))


def test_a_feedback_minimum_sits_between_its_own_and_plain_sacs_3_se_bounds():
    sac = [60.0, 62.0, 64.0, 66.0, 68.0]
    steer = [200.0, 205.0, 210.0, 215.0, 220.0]  # far above sac: kept
    head = [40.0, 80.0, 120.0, 160.0, 200.0]  # mean 120, its mean - 3 SE below sac's: refused
    document = measured(sac, steer, head)
    kept = {e["condition"]: e for e in document["threshold"]}
    assert set(kept) == {SAC.name, STEER_DISCRETE.name}
    entry = kept[STEER_DISCRETE.name]
    sac_upper = 64.0 + 3.0 * np.std(sac, ddof=1) / math.sqrt(BUDGET.test_seeds)
    steer_lower = 210.0 - 3.0 * np.std(steer, ddof=1) / math.sqrt(BUDGET.test_seeds)
    assert entry["baseline_mean"] == 64.0
    assert entry["baseline_upper"] == pytest.approx(sac_upper, abs=1e-3)
    assert entry["min_return"] == pytest.approx((sac_upper + steer_lower) / 2.0, abs=1e-3)
    assert "head-discrete: no threshold" in budget_text(
        BUDGET, {SAC.name: sac, STEER_DISCRETE.name: steer, HEAD_DISCRETE.name: head}, -90.0
    )


def test_a_feedback_minimum_above_sacs_mean_but_within_its_spread_is_refused():
    """A minimum above plain SAC's mean alone lets a build whose expert never acts pass
    whenever its k seeds land high: the minimum must clear sac's mean + 3 SE."""
    sac = [40.0, 55.0, 70.0, 85.0, 100.0]  # mean 70, wide
    steer = [96.0, 98.0, 100.0, 102.0, 104.0]  # mean - 3 SE = 95.3: above 70, below 117
    text = budget_text(
        BUDGET, {SAC.name: sac, STEER_DISCRETE.name: steer, HEAD_DISCRETE.name: steer}, -90.0
    )
    assert "steer-discrete: no threshold" in text
    needed = seeds_to_separate(
        100.0, float(np.std(steer, ddof=1)), 70.0, float(np.std(sac, ddof=1))
    )
    assert f"test_seeds >= {needed}" in text
    wider = Budget(**{**BUDGET.__dict__, "test_seeds": needed})
    kept = tomllib.loads(
        budget_text(
            wider, {SAC.name: sac, STEER_DISCRETE.name: steer, HEAD_DISCRETE.name: steer}, -90.0
        )
    )
    assert STEER_DISCRETE.name in {e["condition"] for e in kept["threshold"]}


def _apart(n: int, mean: float, std: float, base_mean: float, base_std: float) -> bool:
    return mean - 3 * std / math.sqrt(n) > base_mean + 3 * base_std / math.sqrt(n)


def test_seeds_to_separate_is_the_fewest_that_do():
    for sample in [(166.1, 68.6, 69.5, 24.7), (79.0, 56.5, 13.6, 24.2)]:
        k = seeds_to_separate(*sample)
        assert _apart(k, *sample) and (k == 1 or not _apart(k - 1, *sample))
    assert seeds_to_separate(50.0, 1.0, 60.0, 1.0) == math.inf


def test_a_minimum_at_or_below_random_play_is_refused():
    document = measured([-95.0, -85.0, -90.0], [100.0, 110.0, 120.0], [100.0, 101.0, 102.0])
    assert SAC.name not in {e["condition"] for e in document["threshold"]}


def test_only_significant_orderings_with_a_wide_gap_are_kept():
    sac = [60.0, 62.0, 64.0, 66.0, 68.0, 61.0, 63.0, 65.0, 67.0, 69.0]
    steer = [s + 100.0 for s in sac]  # significant, gap of many standard errors
    head = [s + 3.0 for s in sac]  # p > 0.05 at 10 seeds: no ordering
    document = measured(sac, steer, head)
    pairs = {(e["better"], e["worse"]) for e in document["ordering"]}
    assert pairs == {(STEER_DISCRETE.name, SAC.name), (STEER_DISCRETE.name, HEAD_DISCRETE.name)}
    for entry in document["ordering"]:
        assert entry["mann_whitney_p"] < 0.05 and entry["gap_standard_errors"] >= 3.0
    assert ordering_gap_in_standard_errors(steer, sac, 4) > 3.0
    assert ordering_gap_in_standard_errors(head, sac, 4) < 3.0
