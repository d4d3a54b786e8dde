"""Progress of a sweep in its budget's unit: env steps, or episodes with an episode budget."""

from __future__ import annotations

import dataclasses

import pytest

from hfbench.protocol.config import BudgetUnit
from hfbench.sweep.orchestrator import run_sweep
from hfbench.sweep.process_pool import ProgressTally
from hfbench.sweep.progress import LiveReporter, LogReporter
from hfbench.sweep.work_units import SweepOptions
from hfbench.training.batched.trainer import BatchTrainer
from tests.benchmark.training.test_batched_trainer import episode_runs, small_runs


class Recorder:
    """Keeps what a sweep reports."""

    def __init__(self) -> None:
        self.used: list[int] = []

    def start(self, total_runs: int, skipped: int, total: int, unit: BudgetUnit) -> None:
        self.total, self.unit = total, unit

    def advance(self, used: int, resumed: int = 0) -> None:
        self.used.append(used)
        self.resumed = resumed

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


def test_the_rate_and_eta_leave_out_what_was_resumed_from_checkpoints(capsys, monkeypatch):
    reporter = LogReporter()
    reporter.start(2, 0, 1000, BudgetUnit.EPISODES)
    tally = ProgressTally(reporter)
    tally.report("batch-a", 400)  # resumed: its first report, before it trains
    tally.report("batch-b", 0)
    monkeypatch.setattr("time.monotonic", lambda: reporter.started + 60.0)
    tally.report("batch-a", 430)
    tally.report("batch-b", 30)
    tally.show()
    line = capsys.readouterr().err
    assert "460/1000 episodes (400 from checkpoints), 60.0 episodes/min, ETA ≥ 9.0 min" in line


def test_the_live_bar_leaves_what_was_resumed_out_of_its_rate_and_eta(monkeypatch):
    reporter = LiveReporter()
    reporter.start(2, 0, 1000, BudgetUnit.EPISODES)
    try:
        reporter.advance(400, 400)  # a unit resumed with 400 episodes done: no rate yet
        fields = reporter.progress.tasks[0].fields
        assert (fields["rate"], fields["eta"]) == ("—", "—")
        monkeypatch.setattr("time.monotonic", lambda: reporter.started + 60.0)
        reporter.advance(460, 400)
        fields = reporter.progress.tasks[0].fields
        assert (fields["rate"], fields["eta"]) == ("60.0 episodes/min", "≥ 9.0 min")
    finally:
        reporter.close()


def test_a_resumed_batch_first_reports_what_its_checkpoint_had_done(tmp_path):
    checkpoint = tmp_path / "batch.pt"
    first = BatchTrainer(small_runs(steps=300))
    while first.step < 200:  # stopped at step 200, just after a checkpoint
        first.train_step()
    first.save_checkpoint(checkpoint)
    first.close()
    reports: list[int] = []
    resumed = BatchTrainer(small_runs(steps=300))
    resumed.train(reports.append, checkpoint)
    resumed.close()
    assert reports[0] == 4 * 200, reports  # 200 steps of each of the 4 runs
