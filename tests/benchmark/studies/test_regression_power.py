"""The regression suite can fail in the way that matters: a feedback path that silently stops
working (the expert never acts) trains plain SAC, and every feedback condition then falls
below its threshold (``pytest -m regression`` checks every budget, the default run those
with ``ci_expert_disabled``). Each threshold's ``expert_disabled_pass`` in
results/thresholds.toml is the probability that this test finds it passed; the default run
checks that it is small (test_regression.py)."""

from __future__ import annotations

import pytest

from hfbench.protocol.conditions import get_condition
from hfbench.studies.thresholds import (
    PRECISION,
    budget_of,
    load_thresholds,
    per_seed_returns,
    threshold_failure,
)
from hfbench.sweep.orchestrator import run_sweep
from hfbench.sweep.work_units import SweepOptions
from hfbench.training.batched import trainer as batched_trainer

pytestmark = pytest.mark.regression
FEEDBACK_THRESHOLDS = [
    e for e in load_thresholds()["threshold"] if not get_condition(e["condition"]).is_baseline
]
BUDGETS = list(dict.fromkeys(budget_of(e) for e in FEEDBACK_THRESHOLDS))
PARAMS = [
    pytest.param(
        b,
        id=f"{b.scenario}-{b.obs}",
        marks=[] if b.ci_expert_disabled else [pytest.mark.slow],
    )
    for b in BUDGETS
]


@pytest.mark.parametrize("budget", PARAMS)
def test_thresholds_fail_when_the_expert_never_acts(budget, monkeypatch, tmp_path):
    entries = [e for e in FEEDBACK_THRESHOLDS if budget_of(e) == budget]
    configs = [c for e in entries for c in budget.test_configs(e["condition"])]
    assert {c.precision for c in configs} == {e["precision"] for e in entries} == {PRECISION}
    monkeypatch.setattr(batched_trainer, "make_expert", lambda config, env: None)  # the mutation
    result = run_sweep(configs, tmp_path, SweepOptions(workers=1))
    assert len(result.completed) == len(configs)
    returns = per_seed_returns(tmp_path, configs)
    for entry in entries:
        failure = threshold_failure(entry, returns[entry["condition"]])
        assert failure is not None, f"{entry['condition']} passed with the expert disabled"
