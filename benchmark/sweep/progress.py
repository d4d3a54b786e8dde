"""How a sweep shows its progress: a live bar on a terminal, log lines otherwise, or nothing."""

from __future__ import annotations

import sys
import time
from typing import Protocol

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
)

from hfbench.protocol.config import BudgetUnit
from hfbench.records.run_record import RunRecord

LOG_EVERY = 30.0  # seconds between plain progress lines


def describe_run(run: RunRecord) -> str:
    """One line for a finished run."""
    s = run.summary
    train, evaluation = s.train_mean_return, s.eval_mean_return
    return (
        f"{run.scenario} {run.condition} seed {run.seed}: "
        f"train return {'—' if train is None else f'{train:.1f}'}, "
        f"eval {'—' if evaluation is None else f'{evaluation:.1f}'}, "
        f"expert steps {s.expert_steps} "
        f"({run.wall_seconds:.0f} s, {run.steps_per_second or 0:.0f} steps/s)"
    )


class Reporter(Protocol):
    """Receives the events of a sweep. Its budget is counted in one ``BudgetUnit``: env
    steps, or training episodes where the runs have an episode budget. ``advance`` gets the
    budget used so far and, of it, what resumed units had used before this sweep's process
    started them (from their checkpoints): rates and ETAs count only the rest."""

    def start(self, total_runs: int, skipped: int, total: int, unit: BudgetUnit) -> None: ...
    def advance(self, used: int, resumed: int = 0) -> None: ...
    def run_done(self, run: RunRecord) -> None: ...
    def close(self) -> None: ...


class QuietReporter:
    """``--quiet``: nothing at all."""

    def start(self, total_runs: int, skipped: int, total: int, unit: BudgetUnit) -> None:
        """Ignore."""

    def advance(self, used: int, resumed: int = 0) -> None:
        """Ignore."""

    def run_done(self, run: RunRecord) -> None:
        """Ignore."""

    def close(self) -> None:
        """Ignore."""


class LogReporter:
    """Plain lines on stderr: one per finished run, and a progress line every 30 s."""

    def __init__(self) -> None:
        self.done = 0
        self.total = 0
        self.total_budget = 0
        self.unit = BudgetUnit.STEPS
        self.started = time.monotonic()
        self.last_line = self.started

    def _print(self, text: str) -> None:
        print(f"[hfbench] {text}", file=sys.stderr, flush=True)

    def start(self, total_runs: int, skipped: int, total: int, unit: BudgetUnit) -> None:
        """Announce the sweep."""
        self.total, self.total_budget, self.unit = total_runs, total, unit
        self.started = self.last_line = time.monotonic()
        self._print(f"{total_runs} runs to do, {skipped} already complete")

    def advance(self, used: int, resumed: int = 0) -> None:
        """Every ``LOG_EVERY`` seconds: budget used, rate and ETA (of the budget used since
        this process started, ``used - resumed``)."""
        now = time.monotonic()
        rate_eta = pace(used, resumed, self.total_budget, now - self.started, self.unit)
        if now - self.last_line < LOG_EVERY or rate_eta is None:
            return
        self.last_line = now
        resumed_text = f" ({resumed} from checkpoints)" if resumed else ""
        self._print(
            f"{self.done}/{self.total} runs, {used}/{self.total_budget} {self.unit.value}"
            f"{resumed_text}, {rate_eta[0]}, ETA {rate_eta[1]}"
        )

    def run_done(self, run: RunRecord) -> None:
        """One line per finished run."""
        self.done += 1
        self._print(f"[{self.done}/{self.total}] {describe_run(run)}")

    def close(self) -> None:
        """Nothing to tear down."""


def rate_text(used: int, elapsed: float, unit: BudgetUnit) -> str:
    """``"408 steps/s"`` or ``"3.2 episodes/min"``."""
    if unit is BudgetUnit.EPISODES:
        return f"{60.0 * used / max(elapsed, 1e-9):.1f} episodes/min"
    return f"{used / max(elapsed, 1e-9):.0f} steps/s"


def pace(
    used: int, resumed: int, total: int, elapsed: float, unit: BudgetUnit
) -> tuple[str, str] | None:
    """Rate and ETA texts of the budget used since this process started (``used -
    resumed``, in ``unit``) over ``elapsed`` seconds, toward ``total``; None before any."""
    fresh = used - resumed
    if fresh <= 0:
        return None
    return rate_text(fresh, elapsed, unit), eta_text((total - used) * elapsed / fresh, unit)


def eta_text(seconds: float, unit: BudgetUnit) -> str:
    """The ETA in minutes; with an episode budget marked as a lower bound (episodes grow
    longer as the agents learn to drive)."""
    text = f"{seconds / 60:.1f} min"
    return f"≥ {text}" if unit is BudgetUnit.EPISODES else text


class LiveReporter:
    """A rich progress bar of env steps over the whole sweep, with runs done and ETA."""

    def __init__(self) -> None:
        self.console = Console(stderr=True)
        self.progress = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[unit]} · {task.fields[runs]} runs · {task.fields[rate]}"),
            TimeElapsedColumn(),
            # rich's own ETA column would count what resumed units loaded as speed
            TextColumn("ETA {task.fields[eta]}"),
            console=self.console,
        )
        self._task: TaskID | None = None
        self.unit = BudgetUnit.STEPS
        self.done = 0
        self.total = 0
        self.total_budget = 0
        self.started = time.monotonic()

    def start(self, total_runs: int, skipped: int, total: int, unit: BudgetUnit) -> None:
        """Show the bar."""
        self.total, self.unit = total_runs, unit
        self.started = time.monotonic()
        if skipped:
            self.console.print(f"{skipped} runs already complete, skipped")
        self.progress.start()
        self.total_budget = total
        self._task = self.progress.add_task(
            "training", total=total, runs=f"0/{total_runs}", rate="—", eta="—", unit=unit.value
        )

    def advance(self, used: int, resumed: int = 0) -> None:
        """Move the bar to ``used`` (env steps or episodes); the rate and ETA count ``used -
        resumed``."""
        rate_eta = pace(
            used, resumed, self.total_budget, time.monotonic() - self.started, self.unit
        )
        if rate_eta is None:
            self.progress.update(self.task, completed=used)
        else:
            self.progress.update(self.task, completed=used, rate=rate_eta[0], eta=rate_eta[1])

    @property
    def task(self) -> TaskID:
        """The bar's task in ``progress`` (after ``start``)."""
        if self._task is None:
            raise RuntimeError("the progress bar is not started")
        return self._task

    def run_done(self, run: RunRecord) -> None:
        """Print the run's line above the bar."""
        self.done += 1
        self.progress.update(self.task, runs=f"{self.done}/{self.total}")
        self.progress.console.print(describe_run(run), markup=False)  # a name is not markup

    def close(self) -> None:
        """Remove the bar."""
        self.progress.stop()


def make_reporter(quiet: bool) -> Reporter:
    """Nothing with ``quiet``; a live bar on a terminal; plain lines otherwise."""
    if quiet:
        return QuietReporter()
    return LiveReporter() if sys.stderr.isatty() else LogReporter()
