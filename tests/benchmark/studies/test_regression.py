"""Reward-threshold regression: train at the budgets of results/thresholds.toml with the real
stack (the batched trainer, the seeds from ``TEST_FIRST_SEED`` on, never calibrated on) and
assert every threshold and ordering. Entries with ``ci = true`` run by default;
``pytest -m regression`` runs them all."""

from __future__ import annotations

import numpy as np
import pytest

from hfbench.protocol.conditions import get_condition
from hfbench.studies.thresholds import (
    BUDGETS,
    CALIBRATION_SEEDS,
    TEST_FIRST_SEED,
    Budget,
    budget_of,
    load_thresholds,
    per_seed_returns,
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
            run_sweep(configs, folder, SweepOptions(workers=1))
            for name, returns in per_seed_returns(folder, configs).items():
                _returns[(budget, name)] = returns
        assert len(_returns[key]) == budget.test_seeds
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
    """Every budget's feedback conditions have a threshold above plain SAC's mean + 3 SE
    there, the test seeds are not the calibration's, and the published latent observation is
    covered."""
    thresholds = THRESHOLDS["threshold"]
    assert TEST_FIRST_SEED >= CALIBRATION_SEEDS
    assert all(e["measured_seeds"] == CALIBRATION_SEEDS for e in thresholds)
    for budget in BUDGETS:
        for condition in budget.conditions:
            entries = [
                e for e in thresholds if budget_of(e) == budget and e["condition"] == condition
            ]
            assert len(entries) == 1, f"{budget.scenario} {budget.obs} {condition}: no threshold"
            if not get_condition(condition).is_baseline:
                # above sac's mean + 3 SE, hence above its mean: a disabled expert fails
                assert entries[0]["min_return"] > entries[0]["baseline_upper"]
                assert entries[0]["baseline_upper"] > entries[0]["baseline_mean"]
    assert any(e["obs"] == "latent" and e["ci"] for e in thresholds)
