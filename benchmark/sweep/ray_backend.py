"""``--backend ray``: a sweep's work units as Ray tasks, on an existing cluster or a local Ray.

The same units as the local pool (``sweep.WorkUnit``: one run for the sb3 trainer, a batch
for the batched one). Each task runs in a fresh worker process (``max_calls=1``), as libsumo
needs, and returns its runs' outputs; the driver writes each run file (and, before it, the
policy zip) as its task returns, so workers need no shared disk for results. A batch's
checkpoint is written by its task to the sweep folder it is given (give a folder every node
shares to resume on a cluster).
Progress comes back through a Ray queue (``ray.util.queue.Queue``) as ``(unit key, steps)``,
as the local pool's manager queue does. TensorBoard logs are written by the worker to the
folder named on the machine it runs on: on a local Ray that is this machine; on a cluster,
give a folder every node shares.
A local Ray (no ``--address``) is started with a reaper (``ray_reaper``): after a ``kill -9``
of the driver none of its processes stays (Ray's agents alone would linger about a minute).
``--address auto`` joins a Ray that ``ray start`` started on this machine.
"""

from __future__ import annotations

import logging
import os
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hfbench.scenarios.common.errors import UserError
from hfbench.sweep.process_pool import POLL_SECONDS, ProgressTally
from hfbench.sweep.progress import Reporter
from hfbench.sweep.ray_reaper import start_reaper
from hfbench.sweep.work_units import Outcome, SweepResult, WorkUnit, finish_unit, interrupted


def _remote(
    function: Callable[..., list[Outcome]], args: tuple[Any, ...], progress_queue: Any
) -> list[Outcome]:
    """The task: one unit's outcomes (a failed run comes back as its ``RunFailed``)."""
    return function(*args, progress_queue)


def _reaped_local_ray(address: str | None, initialized: bool) -> dict[str, Any]:
    """``ray.init``'s arguments for a local Ray that leaves no process after the driver.

    A local Ray (no ``address``, no ``RAY_ADDRESS``, none started yet in this process) gets
    a temp root of its own, and ``ray_reaper`` kills whatever still writes into it once this
    process has ended (``kill -9`` included). Elsewhere (a cluster, not Linux) it is {}.
    """
    if address is not None or os.environ.get("RAY_ADDRESS") or initialized:
        return {}
    if not sys.platform.startswith("linux"):
        return {}
    base = os.environ.get("RAY_TMPDIR") or "/tmp"  # short: Ray's socket paths live in it
    root = Path(tempfile.mkdtemp(prefix="hfbench-ray-", dir=base))
    start_reaper(root)
    return {"_temp_dir": str(root)}


def run_on_ray(
    units: list[WorkUnit],
    out: Path,
    address: str | None,
    reporter: Reporter,
    result: SweepResult,
) -> None:
    """Run every unit as a Ray task, delivering each unit's runs as its task returns.

    Args:
        units: The sweep's units still to do.
        out: Sweep folder.
        address: Ray cluster address, or None to start a local Ray of this sweep's own.
        reporter: Progress display.
        result: Where written and failed runs are recorded.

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
        ray.init(
            address=address,
            ignore_reinit_error=True,
            log_to_driver=False,
            logging_level=logging.ERROR,  # its INFO lines are not the sweep's output
            **_reaped_local_ray(address, ray.is_initialized()),
        )
    except (ConnectionError, RuntimeError, ValueError) as error:
        raise UserError(f"cannot reach the Ray cluster at {address}: {error}") from None
    task = ray.remote(num_cpus=1, max_calls=1)(_remote)
    progress_queue = Queue()
    pending = {task.remote(u.function, u.args, progress_queue): u for u in units}
    tally = ProgressTally(reporter)
    try:
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1, timeout=POLL_SECONDS)
            for ref in done:
                unit = pending.pop(ref)
                outcomes = ray.get(ref)
                tally.unit_done(unit)
                finish_unit(unit, outcomes, out, result, reporter)
            tally.drain(progress_queue)
            tally.show()
    except KeyboardInterrupt as error:  # Ctrl-C, or SIGTERM (Terminated)
        for ref in pending:
            ray.cancel(ref, force=True)
        raise interrupted(error, result.complete) from None
    finally:
        progress_queue.shutdown()
