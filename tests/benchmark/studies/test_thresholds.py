"""The thresholds' measurement rules (``hfbench.studies.thresholds.measure_budget``), on given
returns."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from hfbench.protocol.conditions import HEAD_DISCRETE, SAC, STEER_DISCRETE
from hfbench.studies import threshold_risk
from hfbench.studies.thresholds import (
    EXPERT_DISABLED_MAX_PASS,
    PRECISION,
    Budget,
    budget_text,
    measure_budget,
    run_false_failure,
    thresholds_text,
)

BUDGET = Budget(
    scenario="curvy_loop",
    obs="truth",
    steps=6000,
    feedback_steps=5000,
    conditions=(SAC.name, STEER_DISCRETE.name, HEAD_DISCRETE.name),
    test_seeds=4,
    ci_conditions=(SAC.name, STEER_DISCRETE.name),
    false_failure=0.002,
    calibration_seeds=5,
)
SAC_RETURNS = [60.0, 62.0, 64.0, 66.0, 68.0]


def measured(sac, steer, head, random_return=-90.0, budget=BUDGET):
    returns = {SAC.name: sac, STEER_DISCRETE.name: steer, HEAD_DISCRETE.name: head}
    return tomllib.loads(budget_text(budget, returns, random_return))


def test_every_minimum_fails_a_working_build_with_the_budgets_probability():
    steer = [200.0, 205.0, 210.0, 215.0, 220.0]
    kept = {e["condition"]: e for e in measured(SAC_RETURNS, steer, steer)["threshold"]}
    assert set(kept) == {SAC.name, STEER_DISCRETE.name, HEAD_DISCRETE.name}
    for condition, values in [(SAC.name, SAC_RETURNS), (STEER_DISCRETE.name, steer)]:
        entry = kept[condition]
        assert entry["min_return"] == pytest.approx(
            threshold_risk.predictive_lower_bound(
                np.mean(values), np.std(values, ddof=1), 5, 4, 0.002
            ),
            abs=1e-3,
        )
        assert entry["false_failure"] == pytest.approx(0.002, rel=1e-2)
        assert entry["precision"] == PRECISION
        assert entry["vehicle"] == BUDGET.vehicle
    assert "expert_disabled_pass" not in kept[SAC.name]
    assert kept[STEER_DISCRETE.name]["expert_disabled_pass"] < 1e-6


def test_a_feedback_minimum_that_plain_sac_reaches_is_refused():
    """A minimum above plain SAC's mean alone lets a build whose expert never acts pass
    whenever its k seeds land high: the minimum is refused where plain SAC's k-seed mean
    reaches it with a probability above ``EXPERT_DISABLED_MAX_PASS``, and the message says
    how many test seeds would do."""
    sac = [40.0, 55.0, 70.0, 85.0, 100.0]  # mean 70, wide
    steer = [116.0, 118.0, 120.0, 122.0, 124.0]
    text = budget_text(
        BUDGET, {SAC.name: sac, STEER_DISCRETE.name: steer, HEAD_DISCRETE.name: steer}, -90.0
    )
    assert "steer-discrete: no threshold" in text
    needed = threshold_risk.seeds_to_separate(
        120.0, float(np.std(steer, ddof=1)), 70.0, float(np.std(sac, ddof=1)), 5, 0.002, 0.01
    )
    assert f"test_seeds >= {needed}" in text
    wider = Budget(**{**BUDGET.__dict__, "test_seeds": needed})
    kept = measured(sac, steer, steer, budget=wider)
    entry = {e["condition"]: e for e in kept["threshold"]}[STEER_DISCRETE.name]
    assert entry["expert_disabled_pass"] <= EXPERT_DISABLED_MAX_PASS


def test_a_minimum_at_or_below_random_play_is_refused():
    sac = [-95.0, -85.0, -90.0]
    returns = {SAC.name: sac, STEER_DISCRETE.name: [100.0, 110.0, 120.0]}
    returns[HEAD_DISCRETE.name] = [100.0, 101.0, 102.0]
    document = tomllib.loads(budget_text(BUDGET, returns, -90.0))
    assert SAC.name not in {e["condition"] for e in document["threshold"]}
    text = budget_text(BUDGET, {**returns, SAC.name: [-80.0, -75.0, -85.0]}, -90.0)
    needed = threshold_risk.seeds_above(-80.0, 5.0, 3, -90.0, BUDGET.false_failure)
    assert "sac: no threshold" in text and f"test_seeds >= {needed}" in text


def test_only_significant_orderings_that_rarely_fail_are_kept():
    sac = [60.0, 62.0, 64.0, 66.0, 68.0, 61.0, 63.0, 65.0, 67.0, 69.0]
    steer = [s + 100.0 for s in sac]  # significant, far apart
    head = [s + 3.0 for s in sac]  # p > 0.05 at 10 seeds: no ordering
    document = measured(sac, steer, head)
    pairs = {(e["better"], e["worse"]) for e in document["ordering"]}
    assert pairs == {(STEER_DISCRETE.name, SAC.name), (STEER_DISCRETE.name, HEAD_DISCRETE.name)}
    for entry in document["ordering"]:
        assert entry["mann_whitney_p"] < 0.05 and entry["false_failure"] <= BUDGET.false_failure
    near = [s + 8.0 for s in sac]  # significant, but a 4-seed test fails it too often
    failure = threshold_risk.ordering_failure_probability(
        np.mean(near), np.std(near, ddof=1), np.mean(sac), np.std(sac, ddof=1), 10, 4, 4
    )
    assert failure > BUDGET.false_failure
    document = measured(sac, near, head)
    assert (STEER_DISCRETE.name, SAC.name) not in {
        (e["better"], e["worse"]) for e in document.get("ordering", [])
    }


def test_the_run_totals_sum_the_checks_each_run_makes():
    steer = [200.0, 205.0, 210.0, 215.0, 220.0]
    returns = {SAC.name: SAC_RETURNS, STEER_DISCRETE.name: steer, HEAD_DISCRETE.name: steer}
    gated = Budget(**{**BUDGET.__dict__, "ci_expert_disabled": True})
    for budget in (BUDGET, gated):
        measurement = measure_budget(budget, returns, -90.0)
        document = tomllib.loads(thresholds_text([measurement]))
        entries = document["threshold"] + document["ordering"]
        ci = [e for e in entries if e["ci"]]
        disabled = [e["expert_disabled_pass"] for e in document["threshold"][1:]]
        default = sum(e["false_failure"] for e in ci) + (sum(disabled) if budget is gated else 0)
        everything = sum(e["false_failure"] for e in entries) + sum(disabled)
        assert run_false_failure(document, default_run=True) == pytest.approx(default)
        assert run_false_failure(document, default_run=False) == pytest.approx(everything)
        assert document["false_failure_default_run"] == pytest.approx(default, rel=1e-2)
        assert document["false_failure_regression_run"] == pytest.approx(everything, rel=1e-2)
        assert document["precision"] == PRECISION


def test_the_baseline_may_average_more_test_seeds():
    """Plain SAC's minimum and the orderings against it use its own k; a feedback minimum's
    expert-disabled pass uses the feedback condition's (the disabled build trains those)."""
    budget = Budget(**{**BUDGET.__dict__, "baseline_test_seeds": 9})
    steer = [200.0, 205.0, 210.0, 215.0, 220.0]
    returns = {SAC.name: SAC_RETURNS, STEER_DISCRETE.name: steer, HEAD_DISCRETE.name: steer}
    document = tomllib.loads(budget_text(budget, returns, -90.0))
    kept = {e["condition"]: e for e in document["threshold"]}
    assert kept[SAC.name]["test_seeds"] == 9 and kept[STEER_DISCRETE.name]["test_seeds"] == 4
    sac_std = float(np.std(SAC_RETURNS, ddof=1))
    assert kept[SAC.name]["min_return"] == pytest.approx(
        threshold_risk.predictive_lower_bound(64.0, sac_std, 5, 9, 0.002), abs=1e-3
    )
    minimum = kept[STEER_DISCRETE.name]["min_return"]
    passes = 1.0 - threshold_risk.probability_below(minimum, 64.0, sac_std, 5, 4)
    assert kept[STEER_DISCRETE.name]["expert_disabled_pass"] == pytest.approx(
        passes, rel=1e-2, abs=1e-12
    )
    ordering = {(e["better"], e["worse"]): e for e in document["ordering"]}
    against_sac = ordering[(STEER_DISCRETE.name, SAC.name)]
    assert (against_sac["better_test_seeds"], against_sac["worse_test_seeds"]) == (4, 9)
    assert len(budget.test_configs(SAC.name)) == 9
    assert len(budget.test_configs(STEER_DISCRETE.name)) == 4


def test_probabilities_keep_their_digits_and_stay_floats():
    import tomllib

    from hfbench.studies.thresholds import _toml_value

    for value in (0.0, 0.01352, 0.5, 4.338e-3, 21.659, -72.196):
        parsed = tomllib.loads(f"x = {_toml_value(value)}")["x"]
        assert isinstance(parsed, float)
        assert parsed == pytest.approx(value, rel=1e-3)
