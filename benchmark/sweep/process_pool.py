"""Work units in worker processes of this machine, or in this process, stopping cleanly.

Each unit (``sweep.WorkUnit``) runs in a fresh spawned process (``max_tasks_per_child=1``:
libsumo holds one simulation per process, and a fresh process keeps runs independent);
progress comes back through a multiprocessing manager's queue. Ctrl-C (exit 130), SIGTERM
(143) and a dead worker (1) stop the sweep: workers, manager and resource tracker are gone,
finished run files are kept. Both trainers use this module.
"""

from __future__ import annotations

import multiprocessing
import os
import queue
import signal
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager, suppress
from multiprocessing import resource_tracker
from multiprocessing.managers import SyncManager
from pathlib import Path
from typing import Any

from hfbench.sweep.progress import Reporter
from hfbench.sweep.quiet_spawn import quiet_orphan_spawns
from hfbench.sweep.work_units import (
    SweepInterrupted,
    SweepResult,
    Terminated,
    WorkUnit,
    finish_unit,
    interrupted,
)

POLL_SECONDS = 0.5
KILL_SECONDS = 10.0  # [s] at most spent killing workers after Ctrl-C or SIGTERM


PARENT_POLL_SECONDS = 0.5  # [s] how often a child checks that the sweep's process lives
EXIT_ORPHANED = 1  # a child's exit status once its parent has gone


def child_signals(parent: int | None = None) -> None:
    """A worker's signal set-up (its initializer): Ctrl-C goes to the whole process group,
    and the parent alone decides what stops.

    A child starts with SIGINT and SIGTERM blocked (inherited from the thread that spawned
    it, see ``signals_blocked``); it keeps ignoring SIGINT and takes SIGTERM again, so that
    the parent can stop it. With ``parent`` it also watches that process
    (``watch_parent``): after a ``kill -9`` of the sweep nothing else would stop it.

    Args:
        parent: Process id of the sweep, or None for no watch.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    if parent is not None:
        watch_parent(parent)


def watch_parent(parent: int) -> threading.Thread:
    """Exit this process (status ``EXIT_ORPHANED``, at once) within ``PARENT_POLL_SECONDS``
    of its parent's end, from a daemon thread polling ``os.getppid()``: an orphan is
    re-parented, so its parent id changes. The resource tracker then sees its last client
    go and ends as well. Also silences the ``BrokenPipeError``/``EOFError`` tracebacks
    that multiprocessing's start-up would print when the parent is killed meanwhile.

    Args:
        parent: The process id the parent had (``os.getpid()`` there).
    """

    def exit_when_orphaned() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_SECONDS)
        os._exit(EXIT_ORPHANED)

    previous = sys.excepthook

    def quiet_when_orphaned(kind: type[BaseException], error: BaseException, tb: Any) -> None:
        if os.getppid() != parent and issubclass(kind, EOFError | OSError):
            os._exit(EXIT_ORPHANED)  # the parent was killed while this child talked to it
        previous(kind, error, tb)

    sys.excepthook = quiet_when_orphaned
    thread = threading.Thread(target=exit_when_orphaned, name="hfbench-parent-watch", daemon=True)
    thread.start()
    return thread


@contextmanager
def signals_blocked() -> Iterator[None]:
    """Block SIGINT and SIGTERM in this thread while it starts child processes.

    A spawned child inherits the blocked mask, so a Ctrl-C that reaches the whole process
    group while a child is still starting (before it can ignore SIGINT) cannot print a
    ``KeyboardInterrupt`` traceback there; the executor's manager thread, started inside,
    keeps the mask for the workers it spawns later. Signals that arrive meanwhile are
    delivered when the block ends.

    Python's resource tracker is started first, outside the block: starting it unblocks
    SIGINT and SIGTERM in the calling thread (``resource_tracker.ensure_running`` blocks
    them around its own spawn, then unblocks them whatever the mask was before), which
    would leave every child spawned after it unprotected.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    resource_tracker.ensure_running()
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


@contextmanager
def sigterm_stops_sweep() -> Iterator[None]:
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
    """Cancel the units not started and kill every worker, also one the executor's thread is
    just starting to replace a finished one (``max_tasks_per_child=1``).

    ``shutdown(wait=False)`` would drop the executor's process table while its thread may
    still respawn a worker (a ``TypeError`` traceback there, Python 3.11) and leave a queued
    unit training; so the shutdown is flagged as ``shutdown()`` does, and the workers are
    killed until that thread has seen the broken pool and ended.
    """
    for future in pending:
        future.cancel()
    thread = getattr(executor, "_executor_manager_thread", None)
    with executor._shutdown_lock:
        executor._cancel_pending_futures = True
        executor._shutdown_thread = True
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
        manager.shutdown()  # set by start()
    process = getattr(manager, "_process", None)
    if process is not None and process.is_alive():
        process.terminate()
        process.join(timeout=5)


class ProgressTally:
    """Budget used over a sweep's units (env steps or episodes, ``RunConfig.budget_unit``):
    finished units' budgets plus the latest report of each unit still running. Every unit
    reports once as it starts, before it trains: that first report is what it resumed from
    its checkpoint (0 for a fresh unit)."""

    def __init__(self, reporter: Reporter) -> None:
        self.reporter = reporter
        self.finished_budget = 0
        self.running: dict[str, int] = {}
        self.resumed: dict[str, int] = {}
        self.finished: set[str] = set()

    def report(self, key: str, used: int) -> None:
        """A worker's ``(unit key, budget used)``; late reports of finished units are dropped."""
        if key not in self.finished:
            self.resumed.setdefault(key, used)
            self.running[key] = used

    def unit_done(self, unit: WorkUnit) -> None:
        """A unit has returned: count its whole budget."""
        self.finished.add(unit.key)
        self.running.pop(unit.key, None)
        self.finished_budget += unit.budget

    def drain(self, progress_queue: Any) -> None:
        """Take every report waiting in a queue (``get_nowait`` until ``queue.Empty``)."""
        while True:
            try:
                self.report(*progress_queue.get_nowait())
            except queue.Empty:
                return

    def show(self) -> None:
        """Pass the total to the reporter."""
        used = self.finished_budget + sum(self.running.values())
        self.reporter.advance(used, sum(self.resumed.values()))


class _LocalQueue:
    """The progress queue of a unit run in this process: reports go straight to the tally."""

    def __init__(self, tally: ProgressTally) -> None:
        self.tally = tally

    def put(self, item: tuple[str, int]) -> None:
        self.tally.report(*item)
        self.tally.show()


def run_here(unit: WorkUnit, out: Path, reporter: Reporter, result: SweepResult) -> None:
    """Run one unit in this process (no start-up cost; for a sweep of one batch).

    Raises:
        SweepInterrupted: Ctrl-C (130) or SIGTERM (143); the unit's checkpoint is kept.
    """
    tally = ProgressTally(reporter)
    try:
        outcomes = unit.function(*unit.args, _LocalQueue(tally))
    except KeyboardInterrupt as error:  # Ctrl-C, or SIGTERM (Terminated)
        raise interrupted(error, result.complete) from None
    finish_unit(unit, outcomes, out, result, reporter)


def run_in_pool(
    units: list[WorkUnit], out: Path, workers: int, reporter: Reporter, result: SweepResult
) -> None:
    """Run every unit in a pool of ``workers`` spawned processes, delivering each unit's
    runs as it returns.

    Raises:
        SweepInterrupted: Ctrl-C (130), SIGTERM (143) or a dead worker (1).
    """
    with quiet_orphan_spawns(EXIT_ORPHANED):
        _run_in_pool(units, out, workers, reporter, result)


def _run_in_pool(
    units: list[WorkUnit], out: Path, workers: int, reporter: Reporter, result: SweepResult
) -> None:
    context = multiprocessing.get_context("spawn")
    tally = ProgressTally(reporter)
    manager: SyncManager | None = None
    executor: ProcessPoolExecutor | None = None
    pending: dict[Future, WorkUnit] = {}
    try:
        with signals_blocked():
            manager = SyncManager(ctx=context)
            manager.start(child_signals, (os.getpid(),))
            progress_queue = manager.Queue()
            executor = ProcessPoolExecutor(
                max(1, min(workers, len(units))),
                mp_context=context,
                initializer=child_signals,
                initargs=(os.getpid(),),
                max_tasks_per_child=1,
            )
            pending = {
                executor.submit(unit.function, *unit.args, progress_queue): unit for unit in units
            }
        while pending:
            done, _ = wait(set(pending), timeout=POLL_SECONDS, return_when=FIRST_COMPLETED)
            for future in done:
                unit = pending.pop(future)
                outcomes = future.result()
                tally.unit_done(unit)
                finish_unit(unit, outcomes, out, result, reporter)
            tally.drain(progress_queue)
            tally.show()
    except KeyboardInterrupt as error:  # Ctrl-C, or SIGTERM (Terminated)
        if executor is not None:
            _terminate(executor, set(pending))
        raise interrupted(error, result.complete) from None
    except BrokenProcessPool:
        if executor is not None:
            _terminate(executor, set(pending))
        raise SweepInterrupted(
            f"a worker process died: {result.complete} runs complete; run the same command "
            "again to finish the rest"
        ) from None
    finally:
        if executor is not None:
            executor.shutdown(wait=True, cancel_futures=True)
        if manager is not None:
            _stop_manager(manager)
