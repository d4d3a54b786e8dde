"""The regression suite can fail in the way that matters: a feedback path that silently stops
working (the expert never acts) drops a feedback condition below its threshold."""

from __future__ import annotations

import pytest

from hfbench import run
from hfbench.conditions import ORACLE_DISCRETE
from hfbench.thresholds import budget_of, load_thresholds, threshold_failure

pytestmark = pytest.mark.regression


def test_threshold_fails_when_the_expert_never_acts(monkeypatch):
    entry = next(
        e for e in load_thresholds()["threshold"] if e["condition"] == ORACLE_DISCRETE.name
    )
    budget = budget_of(entry)
    configs = [c for c in budget.configs(budget.test_seeds) if c.condition == entry["condition"]]
    monkeypatch.setattr(run, "make_expert", lambda config, env: None)  # the mutation
    records = [run.execute(config) for config in configs]
    assert all(r.summary.expert_steps == 0 for r in records)
    failure = threshold_failure(entry, [r.summary.train_mean_return for r in records])
    assert failure is not None, "the threshold passed with the expert disabled"
