"""``--backend ray``: the sweep's runs as Ray tasks, on an existing cluster or a local Ray.

Each task runs in a fresh worker process (``max_calls=1``), as libsumo needs; the driver
writes each run file atomically as its task returns, so workers need no shared disk.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from hfbench.config import RunConfig
from hfbench.progress import Reporter
from hfbench.runfile import runs_dir, write_json_atomic
from hfbench.scenarios.errors import UserError


def _remote_execute(config: dict) -> dict:
    from hfbench.run import execute

    return execute(RunConfig.from_dict(config)).to_dict()


def run_on_ray(
    todo: list[RunConfig], out: Path, address: str | None, reporter: Reporter
) -> Iterator[Path]:
    """Run ``todo`` as Ray tasks; yields each run file as it is written.

    Args:
        todo: Runs to do.
        out: Sweep folder.
        address: Ray cluster address, or None to start (or join) a local Ray.
        reporter: Progress display.

    Raises:
        UserError: Ray is not installed or the cluster cannot be reached.
    """
    try:
        import ray
    except ImportError:
        raise UserError("--backend ray needs Ray: pip install 'hfbench[ray]'") from None
    try:
        ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
    except (ConnectionError, RuntimeError, ValueError) as error:
        raise UserError(f"cannot reach the Ray cluster at {address}: {error}") from None
    task = ray.remote(num_cpus=1, max_calls=1)(_remote_execute)
    pending = {task.remote(c.to_dict()): c for c in todo}
    finished_steps = 0
    try:
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                config = pending.pop(ref)
                document = ray.get(ref)
                path = runs_dir(out) / config.file_name()
                write_json_atomic(path, document)
                finished_steps += config.steps
                reporter.run_done(document)
                reporter.advance(finished_steps)
                yield path
    except KeyboardInterrupt:
        for ref in pending:
            ray.cancel(ref, force=True)
        from hfbench.runner import SweepInterrupted

        raise SweepInterrupted(
            "interrupted: run the same command again to finish the rest"
        ) from None
