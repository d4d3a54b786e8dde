"""``--trainer batched --backend ray``: each batch of the sweep as one Ray task.

As ``hfbench.ray_backend`` does for single runs: a fresh worker process per task
(``max_calls=1``); the task returns its run files' contents and the driver writes them, so
workers need no shared disk. Policies and checkpoints are written by the task to the sweep
folder it is given (a shared folder on a cluster).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hfbench.config import RunConfig
from hfbench.progress import Reporter
from hfbench.scenarios.errors import UserError


def _remote_batch(
    configs: list[dict[str, Any]], out: str, device: str, every: int, save: bool
) -> tuple[list[tuple[str, dict[str, Any]]], list[str]]:
    from hfbench.batched_runner import execute_batch

    return execute_batch(configs, out, device, 1, every, None, save)


def run_batches_on_ray(
    batches: list[list[RunConfig]],
    out: Path,
    address: str | None,
    reporter: Reporter,
    result: Any,
    device: str,
    checkpoint_every: int,
    save_policies: bool,
) -> None:
    """Run each batch as a Ray task, collecting run files into ``result`` as tasks finish.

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
    from hfbench.batched_runner import _collect
    from hfbench.runfile import write_json_atomic

    task = ray.remote(num_cpus=1, max_calls=1)(_remote_batch)
    pending = [
        task.remote([c.to_dict() for c in b], str(out), device, checkpoint_every, save_policies)
        for b in batches
    ]
    finished_steps = 0
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        for ref in done:
            written, failed = ray.get(ref)
            for path, document in written:
                write_json_atomic(Path(path), document)
                finished_steps += document["config"]["steps"]
            _collect(result, reporter, written, failed)
            reporter.advance(finished_steps)
