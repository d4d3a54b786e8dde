"""Reward-threshold regression: train at the budgets of results/thresholds.toml with the real
stack and assert every threshold and ordering. Entries with ``ci = true`` run by default;
``pytest -m regression`` runs them all."""

from __future__ import annotations

import numpy as np
import pytest

from hfbench.runner import run_sweep
from hfbench.sweep import SweepOptions
from hfbench.thresholds import (
    Budget,
    budget_of,
    load_thresholds,
    per_seed_returns,
    threshold_failure,
)

THRESHOLDS = load_thresholds()
_returns: dict[tuple[Budget, str], list[float]] = {}


def _params(kind: str) -> list:
    params = []
    for entry in THRESHOLDS[kind]:
        marks = [pytest.mark.regression] + ([] if entry["ci"] else [pytest.mark.slow])
        name = entry.get("condition") or f"{entry['better']}>{entry['worse']}"
        params.append(pytest.param(entry, marks=marks, id=f"{entry['scenario']}-{name}"))
    return params


@pytest.fixture(scope="module")
def returns_of(tmp_path_factory):
    """Per-seed mean training returns of a condition at a budget, trained once per session."""

    def get(budget: Budget, condition: str) -> list[float]:
        key = (budget, condition)
        if key not in _returns:
            folder = tmp_path_factory.mktemp(f"{budget.scenario}-{condition}")
            seeds = budget.configs(budget.test_seeds)
            configs = [c for c in seeds if c.condition == condition]
            run_sweep(configs, folder, SweepOptions(workers=2))
            _returns[key] = per_seed_returns(folder)[condition]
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
