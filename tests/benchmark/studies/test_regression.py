"""Reward-threshold regression: train at the budgets of results/thresholds.toml with the real
stack (the batched trainer at the pinned ``PRECISION``, fp32 on every CPU, the seeds from
``TEST_FIRST_SEED`` on, never calibrated on) and assert every threshold and ordering. Entries
with ``ci = true`` run by default; ``pytest -m regression`` runs them all."""

from __future__ import annotations

import numpy as np
import pytest

from hfbench.protocol.conditions import get_condition
from hfbench.studies.threshold_risk import ordering_failure_probability, probability_below
from hfbench.studies.thresholds import (
    BUDGETS,
    DEFAULT_RUN_MAX_FAILURE,
    EXPERT_DISABLED_MAX_PASS,
    PRECISION,
    TEST_FIRST_SEED,
    Budget,
    budget_of,
    load_thresholds,
    per_seed_returns,
    run_false_failure,
    threshold_failure,
)
from hfbench.sweep.orchestrator import run_sweep
from hfbench.sweep.work_units import SweepOptions

THRESHOLDS = load_thresholds()
_returns: dict[tuple[Budget, str], list[float]] = {}


def _params(kind: str) -> list:
    params = []
    for entry in THRESHOLDS[kind]:
        marks = [pytest.mark.regression] + ([] if entry["ci"] else [pytest.mark.slow])
        name = entry.get("condition") or f"{entry['better']}>{entry['worse']}"
        ident = f"{entry['scenario']}-{entry['obs']}-{name}"
        params.append(pytest.param(entry, marks=marks, id=ident))
    return params


@pytest.fixture(scope="module")
def returns_of(tmp_path_factory):
    """Per-seed mean training returns of a condition at a budget, trained once per session."""

    def get(budget: Budget, condition: str) -> list[float]:
        key = (budget, condition)
        if key not in _returns:
            # A budget's CI conditions train together, as one batch, and so do the others
            # (``pytest -m regression``).
            ci = condition in budget.ci_conditions
            conditions = tuple(c for c in budget.conditions if (c in budget.ci_conditions) == ci)
            folder = tmp_path_factory.mktemp(f"{budget.scenario}-{budget.obs}-{condition}")
            configs = [c for name in conditions for c in budget.test_configs(name)]
            assert {c.precision for c in configs} == {PRECISION}
            run_sweep(configs, folder, SweepOptions(workers=1))
            for name, returns in per_seed_returns(folder, configs).items():
                _returns[(budget, name)] = returns
        assert len(_returns[key]) == budget.seeds_of(condition)
        return _returns[key]

    return get


@pytest.mark.parametrize("entry", _params("threshold"))
def test_reward_threshold(entry, returns_of):
    assert entry["min_return"] > entry["random_return"], "a threshold that cannot fail"
    failure = threshold_failure(entry, returns_of(budget_of(entry), entry["condition"]))
    assert failure is None, failure


@pytest.mark.parametrize("entry", _params("ordering"))
def test_ordering(entry, returns_of):
    budget = budget_of(entry)
    better = float(np.mean(returns_of(budget, entry["better"])))
    worse = float(np.mean(returns_of(budget, entry["worse"])))
    assert better > worse, (
        f"{entry['better']} ({better:.1f}) not above {entry['worse']} ({worse:.1f})"
    )


def test_the_thresholds_defend_the_claims():
    """Every budget's feedback conditions have a threshold that plain SAC (a build whose
    expert never acts) rarely reaches, every entry was measured at the pinned precision on
    the budget's car and seeds, the test seeds are not the calibration's, the published
    latent observation is covered, and one default run fails a working build with a
    probability of at most ``DEFAULT_RUN_MAX_FAILURE``."""
    thresholds = THRESHOLDS["threshold"]
    assert THRESHOLDS["precision"] == PRECISION
    assert max(b.calibration_seeds for b in BUDGETS) <= TEST_FIRST_SEED
    for entry in [*thresholds, *THRESHOLDS["ordering"]]:
        budget = budget_of(entry)
        assert entry["precision"] == PRECISION
        assert entry["vehicle"] == budget.car
        assert entry["measured_seeds"] == budget.calibration_seeds
        if "condition" in entry:
            assert entry["test_seeds"] == budget.seeds_of(entry["condition"])
        else:
            assert entry["better_test_seeds"] == budget.seeds_of(entry["better"])
            assert entry["worse_test_seeds"] == budget.seeds_of(entry["worse"])
        assert entry["false_failure"] <= budget.false_failure * (1 + 1e-3)
    for budget in BUDGETS:
        for condition in budget.conditions:
            entries = [
                e for e in thresholds if budget_of(e) == budget and e["condition"] == condition
            ]
            assert len(entries) == 1, f"{budget.name} {condition}: no threshold"
            if not get_condition(condition).is_baseline:
                assert entries[0]["expert_disabled_pass"] <= EXPERT_DISABLED_MAX_PASS
                assert entries[0]["min_return"] > entries[0]["baseline_mean"]
    assert any(e["obs"] == "latent" and e["ci"] for e in thresholds)
    default = run_false_failure(THRESHOLDS, default_run=True)
    assert default <= DEFAULT_RUN_MAX_FAILURE
    assert THRESHOLDS["false_failure_default_run"] == pytest.approx(default, rel=1e-2)
    everything = run_false_failure(THRESHOLDS, default_run=False)
    assert THRESHOLDS["false_failure_regression_run"] == pytest.approx(everything, rel=1e-2)


def test_the_stated_probabilities_follow_from_the_stated_calibration():
    """Each entry's probabilities, recomputed from the mean, std and seeds beside it."""
    for entry in THRESHOLDS["threshold"]:
        k, n = entry["test_seeds"], entry["measured_seeds"]
        stated = probability_below(
            entry["min_return"], entry["measured_mean"], entry["measured_std"], n, k
        )
        assert entry["false_failure"] == pytest.approx(stated, rel=2e-2, abs=1e-5)
        if "expert_disabled_pass" in entry:
            passes = 1.0 - probability_below(
                entry["min_return"], entry["baseline_mean"], entry["baseline_std"], n, k
            )
            assert entry["expert_disabled_pass"] == pytest.approx(passes, rel=2e-2, abs=1e-5)
    for entry in THRESHOLDS["ordering"]:
        stated = ordering_failure_probability(
            entry["measured_better_mean"],
            entry["measured_better_std"],
            entry["measured_worse_mean"],
            entry["measured_worse_std"],
            entry["measured_seeds"],
            entry["better_test_seeds"],
            entry["worse_test_seeds"],
        )
        assert entry["false_failure"] == pytest.approx(stated, rel=2e-2, abs=1e-5)
