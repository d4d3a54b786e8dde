"""The sweep: every (condition, seed) run in its own worker process, resumable.

One run per process: libsumo holds one simulation per process, and a fresh process per run
keeps runs independent of each other. Finished runs are files (``DIR/runs/*.json``, written
atomically); a sweep skips every run whose file is already complete, so an interrupted sweep
is finished by running the same command again.
"""

from __future__ import annotations

import multiprocessing
import os
import queue
import signal
from collections.abc import Iterable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hfbench.config import RunConfig
from hfbench.progress import QuietReporter, Reporter
from hfbench.runfile import load_run, remove_partial_files, runs_dir, write_json_atomic
from hfbench.transitions import transitions_path

POLL_SECONDS = 0.5


class SweepInterrupted(Exception):
    """The sweep stopped before all runs finished (Ctrl-C or a worker died)."""


@dataclass
class SweepResult:
    """What a sweep did.

    Attributes:
        completed: Run files written by this sweep.
        skipped: Run files that were already complete.
    """

    completed: list[Path] = field(default_factory=list)
    skipped: list[Path] = field(default_factory=list)


def run_path(out: Path, config: RunConfig) -> Path:
    """Where the run file of ``config`` lives in the sweep folder ``out``."""
    return runs_dir(out) / config.file_name()


def execute_to_file(
    config: dict[str, Any],
    out: str,
    progress_queue: Any = None,
    tensorboard_dir: str | None = None,
    record_transitions: bool = False,
) -> tuple[str, dict[str, Any]]:
    """Worker entry point: train one run and write its file atomically.

    Args:
        config: ``RunConfig.to_dict()`` of the run.
        out: Sweep folder.
        progress_queue: Where ``(run_id, steps_done)`` go, or None.
        tensorboard_dir: TensorBoard log folder, or None.
        record_transitions: Also write every step to ``out/transitions/<run stem>.npz``.

    Returns:
        Path of the written run file and its content.
    """
    from hfbench.run import execute

    run_config = RunConfig.from_dict(config)
    run_id = run_config.run_id()

    def report(steps: int) -> None:
        if progress_queue is not None:
            progress_queue.put((run_id, steps))

    transitions = None
    if record_transitions:
        transitions = transitions_path(Path(out), run_config.file_name())
    record = execute(run_config, report, tensorboard_dir, transitions_file=transitions)
    if transitions is not None:
        record.extras["transitions_file"] = transitions.relative_to(out).as_posix()
    document = record.to_dict()
    path = run_path(Path(out), run_config)
    write_json_atomic(path, document)
    return str(path), document


def _ignore_sigint() -> None:
    # Ctrl-C goes to the whole process group; the parent alone decides what stops.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _terminate(executor: ProcessPoolExecutor) -> None:
    processes = list(getattr(executor, "_processes", {}).values())
    executor.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()


def run_sweep(
    configs: Iterable[RunConfig],
    out: Path,
    workers: int | None = None,
    reporter: Reporter | None = None,
    backend: str = "local",
    address: str | None = None,
    tensorboard_dir: Path | None = None,
    record_transitions: bool = False,
) -> SweepResult:
    """Run every config not yet complete in ``out``.

    Args:
        configs: The runs of the sweep.
        out: Sweep folder; run files go to ``out/runs/``.
        workers: Local worker processes, >= 1 (default: the CPU count).
        reporter: Progress display.
        backend: ``"local"`` (a process pool here) or ``"ray"`` (Ray tasks).
        address: Ray cluster address (``ray.init(address=...)``); None starts a local Ray.
        tensorboard_dir: TensorBoard logs of every run go there (local backend), or None.
        record_transitions: Keep every step of each run beside its run file (local backend).

    Returns:
        The files written and skipped.

    Raises:
        SweepInterrupted: Ctrl-C or a dead worker; completed run files are kept.
    """
    reporter = reporter or QuietReporter()
    result = SweepResult()
    remove_partial_files(out)
    todo = []
    for config in configs:
        path = run_path(out, config)
        if load_run(path) is not None:
            result.skipped.append(path)
        else:
            todo.append(config)
    reporter.start(len(todo), len(result.skipped), sum(c.steps for c in todo))
    try:
        if todo and backend == "ray":
            from hfbench.ray_backend import run_on_ray

            for path in run_on_ray(todo, out, address, reporter):
                result.completed.append(path)
        elif todo:
            _run_local(todo, out, workers, reporter, result, tensorboard_dir, record_transitions)
    finally:
        reporter.close()
    return result


def _run_local(
    todo: list[RunConfig],
    out: Path,
    workers: int | None,
    reporter: Reporter,
    result: SweepResult,
    tensorboard_dir: Path | None,
    record_transitions: bool = False,
) -> None:
    n_workers = max(1, min(workers or os.cpu_count() or 1, len(todo)))
    context = multiprocessing.get_context("spawn")
    manager = context.Manager()
    progress_queue = manager.Queue()
    steps_by_run: dict[str, int] = {}
    finished_runs: set[str] = set()
    executor = ProcessPoolExecutor(
        n_workers, mp_context=context, initializer=_ignore_sigint, max_tasks_per_child=1
    )
    try:
        pending: set[Future] = {
            executor.submit(
                execute_to_file,
                c.to_dict(),
                str(out),
                progress_queue,
                str(tensorboard_dir) if tensorboard_dir else None,
                record_transitions,
            )
            for c in todo
        }
        finished_steps = 0
        while pending:
            done, pending = wait(pending, timeout=POLL_SECONDS, return_when=FIRST_COMPLETED)
            for future in done:
                path, document = future.result()
                result.completed.append(Path(path))
                steps_by_run.pop(document["run_id"], None)
                finished_runs.add(document["run_id"])
                finished_steps += document["config"]["steps"]
                reporter.run_done(document)
            while True:
                try:
                    run_id, steps = progress_queue.get_nowait()
                except queue.Empty:
                    break
                if run_id not in finished_runs:
                    steps_by_run[run_id] = steps
            reporter.advance(finished_steps + sum(steps_by_run.values()))
    except KeyboardInterrupt:
        _terminate(executor)
        raise SweepInterrupted(
            f"interrupted: {len(result.completed) + len(result.skipped)} runs complete; "
            "run the same command again to finish the rest"
        ) from None
    except BrokenProcessPool:
        _terminate(executor)
        raise SweepInterrupted(
            f"a worker process died: {len(result.completed) + len(result.skipped)} runs "
            "complete; run the same command again to finish the rest"
        ) from None
    finally:
        executor.shutdown(wait=True, cancel_futures=True)
        manager.shutdown()
