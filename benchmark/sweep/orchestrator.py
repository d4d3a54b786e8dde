"""The sweep: every (condition, seed) run not yet complete, trained and written, resumable.

Finished runs are files (``DIR/runs/*.json``, written atomically); a sweep skips every run
whose file is already complete, so an interrupted sweep is finished by running the same
command again. The trainer decides the work units (``sweep.WorkUnit``): the sb3 trainer
trains each run in its own unit, the batched trainer a batch of runs per unit
(``batched_runner``). The backend runs them: a process pool here (``process_pool``), this
process (one batch), or Ray (``ray_backend``).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterable
from pathlib import Path

from hfbench.protocol.config import BudgetUnit, RunConfig
from hfbench.records.run_files import InvalidRunFile, read_run, remove_partial_files
from hfbench.sweep.batched_units import batch_units
from hfbench.sweep.process_pool import run_here, run_in_pool, sigterm_stops_sweep
from hfbench.sweep.progress import QuietReporter, Reporter
from hfbench.sweep.ray_backend import run_on_ray
from hfbench.sweep.work_units import (
    SweepInterrupted,
    SweepOptions,
    SweepResult,
    WorkUnit,
    run_path,
    train_sb3_unit,
)

__all__ = ["SweepInterrupted", "SweepOptions", "SweepResult", "run_path", "run_sweep"]


def sb3_units(todo: list[RunConfig], out: Path, options: SweepOptions) -> list[WorkUnit]:
    """One unit per run, for the sb3 trainer."""
    board = str(options.tensorboard_dir) if options.tensorboard_dir is not None else None
    return [
        WorkUnit(
            key=c.run_id(),
            function=train_sb3_unit,
            args=(c.to_dict(), str(out), board, options.save_policy, options.record_transitions),
            runs=1,
            budget=c.budget,
        )
        for c in todo
    ]


def todo_runs(configs: Iterable[RunConfig], out: Path, result: SweepResult) -> list[RunConfig]:
    """The configs whose run file is not complete in ``out``; the complete ones are recorded
    as skipped. An unreadable or wrong-schema file is named on stderr and trained again."""
    todo = []
    for config in configs:
        path = run_path(out, config)
        if not path.exists():
            todo.append(config)
            continue
        try:
            read_run(path, out)
        except InvalidRunFile as error:
            print(f"hfbench: warning: {error}; training it again", file=sys.stderr, flush=True)
            todo.append(config)
        else:
            result.skipped.append(path)
    return todo


def default_batches(options: SweepOptions) -> int:
    """Batches per (scenario, protocol) group where ``--workers`` is not given: one per core
    on the CPU, each in its own process on one thread, and one on a CUDA device or on Ray.

    On the 2-vCPU Xeon two one-thread batches ran the ``curvy_loop`` latent 10-run sweep
    about 1.6 times as fast as one batch on both threads (``results/sweep_timing.json``:
    torch's threads share one update poorly, and rendering, encoding and env steps run on one
    core in a single process); the pendulum and truth sweeps gained 2-7 %
    (``results/perf.json``). Runs do not depend on their batch: a run's training returns are
    the same in either layout.
    """
    if options.backend != "local" or options.device != "cpu":
        return 1
    return os.cpu_count() or 1


def run_sweep(
    configs: Iterable[RunConfig],
    out: Path,
    options: SweepOptions | None = None,
    reporter: Reporter | None = None,
) -> SweepResult:
    """Run every config not yet complete in ``out`` with its trainer (``config.trainer``).

    A run that fails (``RunFailed``: its file cannot be written, say the disk is full, or
    its policy diverged) is reported in one line naming it; the other runs go on.

    Args:
        configs: The runs of the sweep, all with the same trainer.
        out: Sweep folder; run files go to ``out/runs/``.
        options: Backend, workers and what to keep (defaults: ``SweepOptions()``).
        reporter: Progress display.

    Returns:
        The files written and skipped, and the runs that failed.

    Raises:
        ValueError: The configs mix trainers.
        SweepInterrupted: Ctrl-C (exit code 130), SIGTERM (143) or a dead worker (1);
            completed run files (and batch checkpoints) are kept, workers and the manager
            are gone.
    """
    configs = list(configs)
    options = options or SweepOptions()
    reporter = reporter or QuietReporter()
    trainers = {c.trainer for c in configs}
    if len(trainers) > 1:
        raise ValueError(f"one trainer per sweep, not {sorted(trainers)}")
    budget_units = {c.budget_unit for c in configs}
    if len(budget_units) > 1:
        raise ValueError("one kind of budget per sweep: all runs by steps or all by episodes")
    unit = budget_units.pop() if budget_units else BudgetUnit.STEPS
    batched = trainers == {"batched"}
    result = SweepResult()
    remove_partial_files(out)
    todo = todo_runs(configs, out, result)
    reporter.start(len(todo), len(result.skipped), sum(c.budget for c in todo), unit)
    if batched:
        workers = options.workers or default_batches(options)
        units = batch_units(todo, out, workers, options)
    else:
        workers = options.workers or os.cpu_count() or 1
        units = sb3_units(todo, out, options)
    try:
        with sigterm_stops_sweep():
            if units and options.backend == "ray":
                run_on_ray(units, out, options.address, reporter, result)
            elif batched and len(units) == 1:
                run_here(units[0], out, reporter, result)
            elif units:
                run_in_pool(units, out, workers, reporter, result)
    except SweepInterrupted:
        remove_partial_files(out)  # what a killed worker was writing
        raise
    finally:
        reporter.close()
    return result
