"""``--backend ray``: the sweep's runs as Ray tasks, on an existing cluster or a local Ray.

Each task runs in a fresh worker process (``max_calls=1``), as libsumo needs; the driver
writes each run file atomically as its task returns (and, before it, the policy zip the
task sends back), so workers need no shared disk.
Progress comes back through a Ray queue (``ray.util.queue.Queue``) as ``(run_id, steps)``,
as the local backend's manager queue does. TensorBoard logs are written by the worker to
``tensorboard_dir`` on the machine it runs on: on a local Ray that is this machine; on a
cluster, give a folder every node shares.
"""

from __future__ import annotations

import queue
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from hfbench.config import RunConfig
from hfbench.policies import write_policy
from hfbench.progress import Reporter
from hfbench.runfile import write_json_atomic
from hfbench.scenarios.errors import UserError
from hfbench.sweep import (
    RunFailed,
    interrupted,
    os_error_reason,
    run_path,
    train_and_write,
)

POLL_SECONDS = 0.5


def _remote_execute(
    config: dict[str, Any],
    out: str,
    progress_queue: Any,
    tensorboard_dir: str | None,
    save_policy: bool = True,
) -> tuple[dict[str, Any], bytes | None] | RunFailed:
    """The task: train one run; its record and policy zip (or None), or the ``RunFailed``
    (returned, not raised, so the driver gets the one-line reason rather than Ray's wrapped
    remote traceback)."""
    run_config = RunConfig.from_dict(config)
    run_id = run_config.run_id()

    def report(steps: int) -> None:
        progress_queue.put_nowait((run_id, steps))

    policy: list[bytes] = []
    try:
        _, document = train_and_write(
            run_config, Path(out), report, tensorboard_dir, False, save_policy, policy
        )
    except RunFailed as failure:
        return failure
    return document, (policy[0] if policy else None)


def _drain(progress_queue: Any, steps_by_run: dict[str, int], finished: set[str]) -> None:
    while True:
        try:
            run_id, steps = progress_queue.get_nowait()
        except queue.Empty:
            return
        if run_id not in finished:
            steps_by_run[run_id] = steps


def run_on_ray(
    todo: list[RunConfig],
    out: Path,
    address: str | None,
    reporter: Reporter,
    tensorboard_dir: Path | None = None,
    save_policy: bool = True,
) -> Iterator[Path | RunFailed]:
    """Run ``todo`` as Ray tasks; yields each run file as it is written, or its failure.

    Args:
        todo: Runs to do.
        out: Sweep folder.
        address: Ray cluster address, or None to start (or join) a local Ray.
        reporter: Progress display: ``advance`` with the env steps done over all runs, and
            ``run_done`` per finished run.
        tensorboard_dir: TensorBoard logs of every run go there (on the worker's machine).
        save_policy: Save each run's final policy to ``out/policies/`` (before its file).

    Raises:
        UserError: Ray is not installed or the cluster cannot be reached.
        SweepInterrupted: Ctrl-C or SIGTERM; pending tasks are cancelled.
    """
    try:
        import ray
        from ray.util.queue import Queue
    except ImportError:
        raise UserError("--backend ray needs Ray: pip install 'hfbench[ray]'") from None
    try:
        ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
    except (ConnectionError, RuntimeError, ValueError) as error:
        raise UserError(f"cannot reach the Ray cluster at {address}: {error}") from None
    task = ray.remote(num_cpus=1, max_calls=1)(_remote_execute)
    progress_queue = Queue()
    board = str(tensorboard_dir) if tensorboard_dir is not None else None
    pending = {
        task.remote(c.to_dict(), str(out), progress_queue, board, save_policy): c for c in todo
    }
    steps_by_run: dict[str, int] = {}
    finished: set[str] = set()
    finished_steps = 0
    complete = 0
    try:
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1, timeout=POLL_SECONDS)
            for ref in done:
                config = pending.pop(ref)
                outcome = ray.get(ref)
                finished.add(config.run_id())
                steps_by_run.pop(config.run_id(), None)
                finished_steps += config.steps
                if isinstance(outcome, RunFailed):
                    yield outcome
                    continue
                outcome, policy = outcome
                path = run_path(out, config)
                try:
                    if policy is not None:
                        write_policy(out, config, policy)
                    write_json_atomic(path, outcome)
                except OSError as error:
                    yield RunFailed(path.name.removesuffix(".json"), os_error_reason(error))
                    continue
                complete += 1
                reporter.run_done(outcome)
                yield path
            _drain(progress_queue, steps_by_run, finished)
            reporter.advance(finished_steps + sum(steps_by_run.values()))
    except KeyboardInterrupt as error:  # Ctrl-C, or SIGTERM (Terminated)
        for ref in pending:
            ray.cancel(ref, force=True)
        raise interrupted(error, complete) from None
    finally:
        progress_queue.shutdown()
