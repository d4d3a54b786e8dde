"""What every sweep backend (process pool, this process, Ray) and both trainers share: the
work unit a worker runs, what it sends back, how the sweep's process writes it, and how a
sweep or one of its runs stops.

A work unit is a list of runs trained together by one call in one worker: a single run for
the sb3 trainer, a batch for the batched one. The worker returns a ``RunOutput`` (the run
file's content and the policy's zip bytes) or a ``RunFailed`` per run and writes no run file;
the sweep's process writes them (``deliver``), so the local pool and Ray workers need no
shared disk for results. ``runner``, ``process_pool``, ``ray_backend`` and
``batched_runner`` import this module; it imports none of them.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple, Protocol

from hfbench.protocol.config import RunConfig
from hfbench.records.provenance import git_commit
from hfbench.records.run_files import runs_dir, write_json_atomic
from hfbench.records.run_record import RunRecord
from hfbench.scenarios.common.errors import UserError
from hfbench.sweep.progress import Reporter

EXIT_INTERRUPTED = 130  # 128 + SIGINT, the shell's code for Ctrl-C
EXIT_TERMINATED = 143  # 128 + SIGTERM
EXIT_FAILED = 1  # a worker died or a run failed: not the user's input (that is 2)


class SweepInterrupted(Exception):
    """The sweep stopped before all runs finished (Ctrl-C, SIGTERM or a dead worker).

    Args:
        message: One line for the user.
        exit_code: What the command exits with: 130 (Ctrl-C), 143 (SIGTERM) or 1.
    """

    def __init__(self, message: str, exit_code: int = EXIT_FAILED) -> None:
        super().__init__(message, exit_code)
        self.message = message
        self.exit_code = exit_code

    def __str__(self) -> str:
        return self.message


class Terminated(KeyboardInterrupt):
    """Raised in the sweep's main thread by its SIGTERM handler; stops it as Ctrl-C does."""


class RunFailed(Exception):
    """One run ended without a run file (its write failed, or it met a user error).

    Raised in the worker and re-raised in the sweep's process; the other runs go on. Plain
    strings only, so it pickles across processes and Ray.

    Args:
        run: The run's file stem (scenario, condition, seed and run id).
        reason: One line: what went wrong.
    """

    def __init__(self, run: str, reason: str) -> None:
        super().__init__(run, reason)
        self.run = run
        self.reason = reason

    def __str__(self) -> str:
        return f"run {self.run} failed: {self.reason}"


def interrupted(error: KeyboardInterrupt, complete: int) -> SweepInterrupted:
    """The ``SweepInterrupted`` for a Ctrl-C (exit 130) or a SIGTERM (``Terminated``, 143).

    Args:
        error: What stopped the sweep.
        complete: Run files complete in the sweep folder (written or skipped).
    """
    what, code = (
        ("terminated", EXIT_TERMINATED)
        if isinstance(error, Terminated)
        else (
            "interrupted",
            EXIT_INTERRUPTED,
        )
    )
    return SweepInterrupted(
        f"{what}: {complete} runs complete; run the same command again to finish the rest", code
    )


def run_path(out: Path, config: RunConfig) -> Path:
    """Where the run file of ``config`` lives in the sweep folder ``out``."""
    return runs_dir(out) / config.file_name()


def one_line(text: str) -> str:
    """``text`` with its line breaks and runs of blanks collapsed to single spaces."""
    return " ".join(str(text).split())


def os_error_reason(error: OSError) -> str:
    """One line for a failed file operation: ``cannot write PATH: No space left on device``."""
    where = f" {error.filename}" if error.filename else ""
    return f"cannot write{where}: {error.strerror or one_line(str(error))}"


class RunOutput(NamedTuple):
    """What a worker sends back for a finished run; the sweep's process writes it.

    Attributes:
        file_name: The run file's name (``RunConfig.file_name()``).
        document: The run file's content (``RunRecord.to_dict()``).
        policy: The final policy in SB3's zip format (``policies.policy_bytes``), or None
            when it is not kept (``--no-save-policy``).
    """

    file_name: str
    document: dict[str, Any]
    policy: bytes | None


Outcome = RunOutput | RunFailed


class ProgressQueue(Protocol):
    """Where a worker reports ``(unit key, env steps done over the unit's runs)``."""

    def put(self, item: tuple[str, int]) -> None:
        """Report one progress tuple."""


@dataclass(frozen=True)
class WorkUnit:
    """Runs one worker trains together in one call.

    Attributes:
        key: Unique in the sweep (the run id, or the batch id); progress tuples carry it.
        function: A module-level function (picklable by reference), called in the worker
            as ``function(*args, progress_queue)``, returning one ``Outcome`` per run.
        args: Its arguments before the queue (plain data: they cross process boundaries).
        runs: Runs in the unit, >= 1.
        budget: Their budgets summed, in the sweep's ``BudgetUnit`` [env steps or episodes].
        checkpoint: The unit's checkpoint file, removed once its runs are written, or None.
    """

    key: str
    function: Callable[..., list[Outcome]]
    args: tuple[Any, ...]
    runs: int
    budget: int
    checkpoint: Path | None = None


@dataclass(frozen=True)
class SweepOptions:
    """How a sweep trains and what it keeps, beyond its runs' configs.

    Attributes:
        workers: Local worker processes (sb3: runs at a time; batched: batches per scenario
            and protocol), >= 1; None: the CPU count for sb3, ``orchestrator.default_batches``
            for batched (one per core on the CPU).
        backend: ``"local"`` (this machine) or ``"ray"`` (Ray tasks).
        address: Ray cluster address (``ray.init(address=...)``); None starts a local Ray.
        tensorboard_dir: TensorBoard logs of every run go there, or None (sb3 trainer).
        save_policy: Save each run's final policy to ``DIR/policies/``.
        record_transitions: Keep every step of each run beside its run file (sb3, local).
        device: ``"cpu"`` or ``"cuda"`` (batched trainer).
        checkpoint_every: Env steps per run between a batch's checkpoints, >= 1, or None
            for one every 5 minutes of training (batched trainer).
    """

    workers: int | None = None
    backend: str = "local"
    address: str | None = None
    tensorboard_dir: Path | None = None
    save_policy: bool = True
    record_transitions: bool = False
    device: str = "cpu"
    checkpoint_every: int | None = None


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

    @property
    def complete(self) -> int:
        """Run files complete in the sweep folder: written or skipped."""
        return len(self.completed) + len(self.skipped)


def report_failure(result: SweepResult, failure: RunFailed) -> None:
    """Record a failed run and say so in one line on stderr."""
    result.failed.append(failure)
    print(f"hfbench: error: {failure}", file=sys.stderr, flush=True)


def deliver(out: Path, outcome: Outcome, result: SweepResult, reporter: Reporter) -> bool:
    """Write one run's policy, then its run file (atomically), or report its failure.

    Returns:
        Whether the run file was written.
    """
    from hfbench.records.policies import write_policy

    if isinstance(outcome, RunFailed):
        report_failure(result, outcome)
        return False
    path = runs_dir(out) / outcome.file_name
    record = RunRecord.from_dict(outcome.document)
    try:
        if outcome.policy is not None:
            write_policy(out, record.config, outcome.policy)
        write_json_atomic(path, outcome.document)
    except OSError as error:
        report_failure(result, RunFailed(path.name.removesuffix(".json"), os_error_reason(error)))
        return False
    result.completed.append(path)
    reporter.run_done(record)
    return True


def finish_unit(
    unit: WorkUnit, outcomes: list[Outcome], out: Path, result: SweepResult, reporter: Reporter
) -> None:
    """Deliver every outcome of a unit; then drop its checkpoint unless a write failed (a
    rerun then resumes there instead of training again)."""
    written = [deliver(out, outcome, result, reporter) for outcome in outcomes]
    writes = [ok for ok, o in zip(written, outcomes, strict=True) if isinstance(o, RunOutput)]
    if unit.checkpoint is not None and all(writes):
        unit.checkpoint.unlink(missing_ok=True)


def train_run(
    config: RunConfig,
    out: Path,
    progress: Callable[[int], None] | None = None,
    tensorboard_dir: str | None = None,
    save_policy: bool = True,
    record_transitions: bool = False,
) -> RunOutput:
    """Train one run with the sb3 trainer (``run.execute``); its output, not yet written.

    Args:
        config: The run.
        out: Sweep folder (transitions are written below it).
        progress: Called with the env steps done so far, or None.
        tensorboard_dir: TensorBoard log folder, or None.
        save_policy: Keep the final policy's zip bytes (``hfbench.records.policies``).
        record_transitions: Write every executed step to
            ``out/transitions/<run file stem>.npz`` (``hfbench.records.transitions``), which the
            record names (``transitions_file``); for the local backend only.

    Raises:
        RunFailed: The run met a user error or a file (transitions, TensorBoard log) could
            not be written; the message names the run.
    """
    from hfbench.records.policies import policy_bytes, policy_file
    from hfbench.records.transitions import transitions_path
    from hfbench.training.sb3_run import execute

    path = run_path(out, config)
    name = path.name.removesuffix(".json")
    kept: list[bytes] = []

    def keep(model: Any) -> str:
        kept.append(policy_bytes(model))
        return policy_file(config)

    try:
        transitions = transitions_path(out, path.name) if record_transitions else None
        record = execute(
            config,
            progress,
            tensorboard_dir,
            transitions_file=transitions,
            keep_policy=keep if save_policy else None,
        )
        if transitions is not None:
            record.extras["transitions_file"] = transitions.relative_to(out).as_posix()
    except OSError as error:
        raise RunFailed(name, os_error_reason(error)) from None
    except UserError as error:
        raise RunFailed(name, one_line(str(error))) from None
    return RunOutput(path.name, record.to_dict(), kept[0] if kept else None)


def train_sb3_unit(
    config: dict[str, Any],
    out: str,
    tensorboard_dir: str | None,
    save_policy: bool,
    record_transitions: bool,
    progress_queue: ProgressQueue | None,
) -> list[Outcome]:
    """Worker entry point of an sb3 unit (one run): its ``RunOutput``, or its ``RunFailed``
    (returned, not raised, so Ray hands back the one-line reason, not a remote traceback).

    Args:
        config: ``RunConfig.to_dict()`` of the run.
        out: Sweep folder.
        tensorboard_dir: TensorBoard log folder, or None.
        save_policy: Keep the final policy.
        record_transitions: Also write every step to ``out/transitions/<run stem>.npz``.
        progress_queue: Where ``(run_id, budget used)`` go, or None.
    """
    git_commit()  # the commit this run trains with, before it trains
    run_config = RunConfig.from_dict(config)
    run_id = run_config.run_id()

    def report(used: int) -> None:
        if progress_queue is not None:
            progress_queue.put((run_id, used))

    report(0)  # an sb3 run starts from scratch: nothing resumed

    try:
        return [
            train_run(
                run_config, Path(out), report, tensorboard_dir, save_policy, record_transitions
            )
        ]
    except RunFailed as failure:
        return [failure]
