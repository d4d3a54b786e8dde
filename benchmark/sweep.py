"""What the sweep backends (local process pool, Ray) share: where a run's file goes, how a
worker trains and writes it, and how a sweep or one of its runs stops.

Both ``runner`` and ``ray_backend`` import this module at the top; it imports neither.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from hfbench.config import RunConfig
from hfbench.runfile import runs_dir, write_json_atomic
from hfbench.scenarios.errors import UserError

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


def train_and_write(
    config: RunConfig,
    out: Path,
    progress: Callable[[int], None] | None = None,
    tensorboard_dir: str | None = None,
    write: bool = True,
    save_policy: bool = True,
    policy_out: list[bytes] | None = None,
    record_transitions: bool = False,
) -> tuple[Path, dict[str, Any]]:
    """Train one run and (with ``write``) write its file atomically; for both backends.

    Args:
        config: The run.
        out: Sweep folder.
        progress: Called with the env steps done so far, or None.
        tensorboard_dir: TensorBoard log folder, or None.
        write: Write the run file here (False: the caller writes it, as the Ray driver does).
        save_policy: Keep the final policy (``hfbench.policies``): written to
            ``out/policies/`` before the run file, or appended to ``policy_out``.
        policy_out: Where the policy's zip bytes go instead of the disk (the Ray driver
            writes them), or None.
        record_transitions: Write every executed step to
            ``out/transitions/<run file stem>.npz`` (``hfbench.transitions``) before the run
            file, which names it (``transitions_file``); for the local backend only.

    Returns:
        The run file's path and its content.

    Raises:
        RunFailed: The run met a user error or its file (or TensorBoard log) could not be
            written; the message names the run.
    """
    from hfbench.policies import policy_bytes, policy_file, write_policy
    from hfbench.run import execute
    from hfbench.transitions import transitions_path

    path = run_path(out, config)
    name = path.name.removesuffix(".json")

    def keep(model: Any) -> str:
        data = policy_bytes(model)
        if policy_out is not None:
            policy_out.append(data)
            return policy_file(config)
        return write_policy(out, config, data)

    try:
        keep_policy = keep if save_policy else None
        transitions = transitions_path(out, path.name) if record_transitions else None
        record = execute(
            config,
            progress,
            tensorboard_dir,
            transitions_file=transitions,
            keep_policy=keep_policy,
        )
        if transitions is not None:
            record.extras["transitions_file"] = transitions.relative_to(out).as_posix()
        document = record.to_dict()
        if write:
            write_json_atomic(path, document)
    except OSError as error:
        raise RunFailed(name, os_error_reason(error)) from None
    except UserError as error:
        raise RunFailed(name, one_line(str(error))) from None
    return path, document
