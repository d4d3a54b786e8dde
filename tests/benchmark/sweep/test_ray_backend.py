"""``--backend ray`` reports progress and writes TensorBoard logs as the local backend does."""

from __future__ import annotations

from pathlib import Path

import pytest

from hfbench.protocol.config import RunConfig
from hfbench.records.run_files import read_run
from hfbench.records.run_record import RunRecord
from hfbench.sweep.orchestrator import run_sweep
from hfbench.sweep.work_units import SweepOptions

ray = pytest.importorskip("ray")

STEPS = 600  # the trainer reports progress every 200 steps


class RecordingReporter:
    """Keeps every event of the sweep."""

    def __init__(self) -> None:
        self.advances: list[int] = []
        self.done: list[RunRecord] = []

    def start(self, total_runs: int, skipped: int, total: int, unit) -> None:
        self.total_steps = total

    def advance(self, steps_done: int, resumed: int = 0) -> None:
        self.advances.append(steps_done)

    def run_done(self, run: RunRecord) -> None:
        self.done.append(run)

    def close(self) -> None:
        pass


@pytest.mark.slow
def test_ray_sweep_reports_progress_and_writes_tensorboard(tmp_path: Path) -> None:
    config = RunConfig(
        scenario="pendulum",
        condition="oracle-discrete",
        seed=0,
        steps=STEPS,
        feedback_steps=200,
        eval_episodes=0,
        trainer="sb3",
    )
    reporter = RecordingReporter()
    board = tmp_path / "tb"
    try:
        options = SweepOptions(backend="ray", tensorboard_dir=board)
        result = run_sweep([config], tmp_path / "out", options, reporter)
    finally:
        ray.shutdown()
    assert len(result.completed) == 1 and not result.failed
    read_run(result.completed[0])
    assert len(reporter.done) == 1
    partial = [s for s in reporter.advances if 0 < s < STEPS]
    assert partial, f"no progress before the run ended: {reporter.advances}"
    assert reporter.advances[-1] == STEPS
    events = list(board.rglob("events.out.tfevents.*"))
    assert len(events) == 1 and events[0].stat().st_size > 0
