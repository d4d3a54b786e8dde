"""The thresholds' measurement rules (``hfbench.thresholds.budget_text``), on given returns."""

from __future__ import annotations

import tomllib

from hfbench.conditions import HEAD_DISCRETE, SAC, STEER_DISCRETE
from hfbench.thresholds import Budget, budget_text, ordering_gap_in_standard_errors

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


def test_a_feedback_minimum_at_or_below_the_sac_mean_is_refused():
    sac = [60.0, 62.0, 64.0, 66.0, 68.0]
    steer = [200.0, 205.0, 210.0, 215.0, 220.0]  # far above sac: kept
    head = [40.0, 80.0, 120.0, 160.0, 200.0]  # mean 120, minimum below sac's 64: refused
    document = measured(sac, steer, head)
    kept = {e["condition"]: e for e in document["threshold"]}
    assert set(kept) == {SAC.name, STEER_DISCRETE.name}
    assert kept[STEER_DISCRETE.name]["min_return"] > kept[STEER_DISCRETE.name]["baseline_mean"]
    assert kept[STEER_DISCRETE.name]["baseline_mean"] == 64.0
    assert "head-discrete: no threshold" in budget_text(
        BUDGET, {SAC.name: sac, STEER_DISCRETE.name: steer, HEAD_DISCRETE.name: head}, -90.0
    )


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
