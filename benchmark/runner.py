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
import sys
import threading
import time
from collections.abc import Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager, suppress
from dataclasses import dataclass, field
from multiprocessing.managers import SyncManager
from pathlib import Path
from typing import Any

from hfbench.config import RunConfig
from hfbench.progress import QuietReporter, Reporter
from hfbench.ray_backend import run_on_ray
from hfbench.runfile import InvalidRunFile, read_run, remove_partial_files
from hfbench.sweep import (
    RunFailed,
    SweepInterrupted,
    Terminated,
    interrupted,
    run_path,
    train_and_write,
)

__all__ = ["SweepInterrupted", "SweepResult", "execute_to_file", "run_path", "run_sweep"]

POLL_SECONDS = 0.5
KILL_SECONDS = 10.0  # [s] at most spent killing workers after Ctrl-C or SIGTERM


@dataclass
class SweepResult:
    """What a sweep did.

    Attributes:
        completed: Run files written by this sweep.
        skipped: Run files that were already complete.
        failed: Runs that ended without a file (``RunFailed``), in the order they failed.
    """

    completed: list[Path] = field(default_factory=list)
    skipped: list[Path] = field(default_factory=list)
    failed: list[RunFailed] = field(default_factory=list)


def execute_to_file(
    config: dict[str, Any],
    out: str,
    progress_queue: Any = None,
    tensorboard_dir: str | None = None,
    save_policy: bool = True,
    record_transitions: bool = False,
) -> tuple[str, dict[str, Any]]:
    """Worker entry point: train one run and write its file atomically.

    Args:
        config: ``RunConfig.to_dict()`` of the run.
        out: Sweep folder.
        progress_queue: Where ``(run_id, steps_done)`` go, or None.
        tensorboard_dir: TensorBoard log folder, or None.
        save_policy: Save the final policy to ``out/policies/`` (``hfbench.policies``).
        record_transitions: Also write every step to ``out/transitions/<run stem>.npz``.

    Returns:
        Path of the written run file and its content.

    Raises:
        RunFailed: The run could not be finished or written (one line naming it).
    """
    run_config = RunConfig.from_dict(config)
    run_id = run_config.run_id()

    def report(steps: int) -> None:
        if progress_queue is not None:
            progress_queue.put((run_id, steps))

    path, document = train_and_write(
        run_config,
        Path(out),
        report,
        tensorboard_dir,
        save_policy=save_policy,
        record_transitions=record_transitions,
    )
    return str(path), document


def _child_signals() -> None:
    # Ctrl-C goes to the whole process group; the parent alone decides what stops. A child
    # starts with SIGINT and SIGTERM blocked (inherited from the thread that spawned it, see
    # _signals_blocked); it keeps ignoring SIGINT and takes SIGTERM again, so that the
    # parent can stop it.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})


_ignore_sigint = _child_signals  # the name the batch scheduler may import


@contextmanager
def _signals_blocked() -> Iterator[None]:
    """Block SIGINT and SIGTERM in this thread while it starts child processes.

    A spawned child inherits the blocked mask, so a Ctrl-C that reaches the whole process
    group while a child is still starting (before it can ignore SIGINT) cannot print a
    ``KeyboardInterrupt`` traceback there; the executor's manager thread, started inside,
    keeps the mask for the workers it spawns later. Python's resource tracker is started
    the same way. Signals that arrive meanwhile are delivered when the block ends.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


@contextmanager
def _sigterm_stops_sweep() -> Iterator[None]:
    """While the sweep runs, SIGTERM raises ``Terminated`` (a ``KeyboardInterrupt``) in the
    main thread, so a ``kill`` stops workers and manager as Ctrl-C does."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise Terminated()

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _terminate(executor: ProcessPoolExecutor, pending: set[Future]) -> None:
    """Cancel the runs not started and kill every worker, also one the executor's thread is
    just starting to replace a finished one (``max_tasks_per_child=1``).

    ``shutdown(wait=False)`` would drop the executor's process table while its thread may
    still respawn a worker (a ``TypeError`` traceback there, Python 3.11) and leave a queued
    run training; so the shutdown is flagged as ``shutdown()`` does, and the workers are
    killed until that thread has seen the broken pool and ended.
    """
    for future in pending:
        future.cancel()
    thread = getattr(executor, "_executor_manager_thread", None)
    with executor._shutdown_lock:  # type: ignore[attr-defined]
        executor._cancel_pending_futures = True  # type: ignore[attr-defined]
        executor._shutdown_thread = True  # type: ignore[attr-defined]
        wakeup = getattr(executor, "_executor_manager_thread_wakeup", None)
        if wakeup is not None:
            wakeup.wakeup()
    deadline = time.monotonic() + KILL_SECONDS
    while True:
        for process in list((getattr(executor, "_processes", None) or {}).values()):
            if process.is_alive():
                process.terminate()
        if thread is None or not thread.is_alive() or time.monotonic() > deadline:
            return
        thread.join(POLL_SECONDS / 10)


def _stop_manager(manager: SyncManager) -> None:
    """Shut the manager down, also when it was interrupted while starting."""
    with suppress(Exception):
        manager.shutdown()  # type: ignore[attr-defined]  # set by start()
    process = getattr(manager, "_process", None)
    if process is not None and process.is_alive():
        process.terminate()
        process.join(timeout=5)


def _run_failed(result: SweepResult, failure: RunFailed) -> None:
    result.failed.append(failure)
    print(f"hfbench: error: {failure}", file=sys.stderr, flush=True)


def run_sweep(
    configs: Iterable[RunConfig],
    out: Path,
    workers: int | None = None,
    reporter: Reporter | None = None,
    backend: str = "local",
    address: str | None = None,
    tensorboard_dir: Path | None = None,
    save_policy: bool = True,
    record_transitions: bool = False,
) -> SweepResult:
    """Run every config not yet complete in ``out``.

    A run file that exists but is unreadable or fails the schema is reported (one line on
    stderr, naming it) and its run is trained again. A run that fails (``RunFailed``: its
    file cannot be written, say the disk is full) is reported in one line naming it; the
    other runs go on.

    Args:
        configs: The runs of the sweep.
        out: Sweep folder; run files go to ``out/runs/``.
        workers: Local worker processes, >= 1 (default: the CPU count).
        reporter: Progress display.
        backend: ``"local"`` (a process pool here) or ``"ray"`` (Ray tasks).
        address: Ray cluster address (``ray.init(address=...)``); None starts a local Ray.
        tensorboard_dir: TensorBoard logs of every run go there, or None.
        save_policy: Save each run's final policy to ``out/policies/``.
        record_transitions: Keep every step of each run beside its run file (local backend).

    Returns:
        The files written and skipped, and the runs that failed.

    Raises:
        SweepInterrupted: Ctrl-C (exit code 130), SIGTERM (143) or a dead worker (1);
            completed run files are kept, workers and the manager are gone.
    """
    reporter = reporter or QuietReporter()
    result = SweepResult()
    remove_partial_files(out)
    todo = []
    for config in configs:
        path = run_path(out, config)
        if not path.exists():
            todo.append(config)
            continue
        try:
            read_run(path)
        except InvalidRunFile as error:
            print(f"hfbench: warning: {error}; training it again", file=sys.stderr, flush=True)
            todo.append(config)
        else:
            result.skipped.append(path)
    reporter.start(len(todo), len(result.skipped), sum(c.steps for c in todo))
    try:
        with _sigterm_stops_sweep():
            if todo and backend == "ray":
                runs = run_on_ray(todo, out, address, reporter, tensorboard_dir, save_policy)
                for outcome in runs:
                    if isinstance(outcome, RunFailed):
                        _run_failed(result, outcome)
                    else:
                        result.completed.append(outcome)
            elif todo:
                _run_local(
                    todo,
                    out,
                    workers,
                    reporter,
                    result,
                    tensorboard_dir,
                    save_policy,
                    record_transitions,
                )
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
    save_policy: bool = True,
    record_transitions: bool = False,
) -> None:
    n_workers = max(1, min(workers or os.cpu_count() or 1, len(todo)))
    context = multiprocessing.get_context("spawn")
    steps_by_run: dict[str, int] = {}
    finished_runs: set[str] = set()
    manager: SyncManager | None = None
    executor: ProcessPoolExecutor | None = None
    pending: set[Future] = set()
    try:
        with _signals_blocked():
            manager = SyncManager(ctx=context)
            manager.start(_child_signals)
            progress_queue = manager.Queue()
            executor = ProcessPoolExecutor(
                n_workers, mp_context=context, initializer=_child_signals, max_tasks_per_child=1
            )
            pending = {
                executor.submit(
                    execute_to_file,
                    c.to_dict(),
                    str(out),
                    progress_queue,
                    str(tensorboard_dir) if tensorboard_dir else None,
                    save_policy,
                    record_transitions,
                )
                for c in todo
            }
        finished_steps = 0
        while pending:
            done, pending = wait(pending, timeout=POLL_SECONDS, return_when=FIRST_COMPLETED)
            for future in done:
                try:
                    path, document = future.result()
                except RunFailed as failure:
                    _run_failed(result, failure)
                    continue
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
    except KeyboardInterrupt as error:  # Ctrl-C, or SIGTERM (Terminated)
        if executor is not None:
            _terminate(executor, pending)
        raise interrupted(error, len(result.completed) + len(result.skipped)) from None
    except BrokenProcessPool:
        if executor is not None:
            _terminate(executor, pending)
        raise SweepInterrupted(
            f"a worker process died: {len(result.completed) + len(result.skipped)} runs "
            "complete; run the same command again to finish the rest"
        ) from None
    finally:
        if executor is not None:
            executor.shutdown(wait=True, cancel_futures=True)
        if manager is not None:
            _stop_manager(manager)
