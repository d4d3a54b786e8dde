"""``--backend ray``: the sweep's runs as Ray tasks, on an existing cluster or a local Ray.

Each task runs in a fresh worker process (``max_calls=1``), as libsumo needs; the driver
writes each run file atomically as its task returns, so workers need no shared disk.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from hfbench.config import RunConfig
from hfbench.policies import write_policy
from hfbench.progress import Reporter
from hfbench.runfile import runs_dir, write_json_atomic
from hfbench.scenarios.errors import UserError


def _remote_execute(config: dict, save_policy: bool) -> tuple[dict, bytes | None]:
    from hfbench.policies import policy_bytes, policy_file
    from hfbench.run import execute

    run_config = RunConfig.from_dict(config)
    kept: list[bytes] = []

    def keep(model) -> str:
        kept.append(policy_bytes(model))  # sent back: workers need no shared disk
        return policy_file(run_config)

    record = execute(run_config, keep_policy=keep if save_policy else None)
    return record.to_dict(), (kept[0] if kept else None)


def run_on_ray(
    todo: list[RunConfig],
    out: Path,
    address: str | None,
    reporter: Reporter,
    save_policy: bool = True,
) -> Iterator[Path]:
    """Run ``todo`` as Ray tasks; yields each run file as it is written.

    Args:
        todo: Runs to do.
        out: Sweep folder.
        address: Ray cluster address, or None to start (or join) a local Ray.
        reporter: Progress display.
        save_policy: Save each run's final policy to ``out/policies/`` (before its file).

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
    pending = {task.remote(c.to_dict(), save_policy): c for c in todo}
    finished_steps = 0
    try:
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                config = pending.pop(ref)
                document, policy = ray.get(ref)
                if policy is not None:
                    write_policy(out, config, policy)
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
