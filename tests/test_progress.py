"""Progress of a sweep in its budget's unit: env steps, or episodes with an episode budget."""

from __future__ import annotations

import dataclasses

import pytest

from hfbench.config import BudgetUnit
from hfbench.progress import LogReporter
from hfbench.runner import run_sweep
from hfbench.sweep import SweepOptions
from tests.test_batched_trainer import episode_runs, small_runs


class Recorder:
    """Keeps what a sweep reports."""

    def __init__(self) -> None:
        self.used: list[int] = []

    def start(self, total_runs: int, skipped: int, total: int, unit: BudgetUnit) -> None:
        self.total, self.unit = total, unit

    def advance(self, used: int) -> None:
        self.used.append(used)

    def run_done(self, run) -> None:
        pass

    def close(self) -> None:
        pass


@pytest.mark.parametrize("trainer", ["batched", "sb3"])
def test_an_episode_budget_is_reported_in_episodes(tmp_path, trainer):
    configs = [dataclasses.replace(c, eval_episodes=0, trainer=trainer) for c in episode_runs()]
    recorder = Recorder()
    run_sweep(configs, tmp_path, SweepOptions(workers=1, save_policy=False), recorder)
    assert recorder.unit is BudgetUnit.EPISODES and recorder.total == 4 * 25
    assert any(0 < used < recorder.total for used in recorder.used), recorder.used
    assert recorder.used == sorted(recorder.used) and recorder.used[-1] <= recorder.total


def test_a_sweep_mixing_step_and_episode_budgets_is_refused(tmp_path):
    with pytest.raises(ValueError, match="one kind of budget"):
        run_sweep([*small_runs()[:1], *episode_runs()[:1]], tmp_path)


def test_the_log_line_says_episodes_and_marks_the_eta_a_lower_bound(capsys, monkeypatch):
    reporter = LogReporter()
    reporter.start(2, 0, 180, BudgetUnit.EPISODES)
    monkeypatch.setattr("time.monotonic", lambda: reporter.started + 60.0)
    reporter.advance(45)
    line = capsys.readouterr().err
    assert "45/180 episodes, 45.0 episodes/min, ETA ≥ 3.0 min" in line
