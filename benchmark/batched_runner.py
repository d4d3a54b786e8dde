"""``--trainer batched``: a sweep's runs grouped into batches, each trained in one process.

Runs that share scenario and protocol (everything but condition and seed) form a group;
``workers`` splits each group into that many batches, each in its own process (or, with one
batch, in this process). A batch checkpoints to ``DIR/checkpoints/<batch id>.pt``; rerunning
the same command resumes it there. Finished runs write the same run files as the sb3 trainer
(``run.execute``) plus their policy in SB3's format (``DIR/policies/<run file stem>.zip``).
"""

from __future__ import annotations

import multiprocessing
import os
import queue
from collections import defaultdict
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hfbench.batched_trainer import DEFAULT_CHECKPOINT_EVERY, BatchTrainer, RunState, batch_id
from hfbench.config import RunConfig
from hfbench.progress import QuietReporter, Reporter
from hfbench.records import RunRecord
from hfbench.runfile import load_run, remove_partial_files, write_json_atomic

CHECKPOINTS_FOLDER = "checkpoints"
POLICIES_FOLDER = "policies"
POLL_SECONDS = 0.5
TRAFFIC_UNSUPPORTED = (
    "--trainer batched does not run traffic scenarios yet (libsumo holds one simulation per "
    "process); use --trainer sb3"
)


@dataclass
class BatchedSweepResult:
    """What a batched sweep did.

    Attributes:
        completed: Run files written by this sweep.
        skipped: Run files that were already complete.
        failed: One line per run that stopped early (its file is not written).
    """

    completed: list[Path] = field(default_factory=list)
    skipped: list[Path] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)


def split_batches(configs: list[RunConfig], workers: int) -> list[list[RunConfig]]:
    """Group runs by (scenario, protocol), then split each group into ``workers`` batches.

    Args:
        configs: The runs to do.
        workers: Batches per group, >= 1 (fewer where a group has fewer runs).

    Returns:
        The batches, each sorted by run file name; deterministic for equal input.
    """
    groups: dict[tuple[str, str], list[RunConfig]] = defaultdict(list)
    for c in configs:
        groups[(c.scenario, c.protocol_id())].append(c)
    batches = []
    for key in sorted(groups):
        runs = sorted(groups[key], key=RunConfig.file_name)
        k = max(1, min(workers, len(runs)))
        size, extra = divmod(len(runs), k)
        start = 0
        for j in range(k):
            end = start + size + (1 if j < extra else 0)
            batches.append(runs[start:end])
            start = end
    return batches


def check_batchable(configs: list[RunConfig]) -> None:
    """Refuse what the batched trainer cannot train.

    Raises:
        UserError: A traffic scenario (one libsumo simulation per process) or camera
            observations (the batched networks are MLPs).
    """
    from hfbench.scenarios.driving_spec import catalogue_names, load_spec
    from hfbench.scenarios.errors import UserError

    catalogue = set(catalogue_names())
    for c in configs:
        if c.net is None and c.scenario in catalogue and load_spec(c.scenario).traffic:
            raise UserError(TRAFFIC_UNSUPPORTED)
        if c.obs == "camera":
            raise UserError(
                "--trainer batched trains MLP policies: use --obs truth or latent, or "
                "--trainer sb3 for camera"
            )


def policy_path(out: Path, config: RunConfig) -> Path:
    """Where the saved policy of ``config`` goes: ``DIR/policies/<run file stem>.zip``."""
    return out / POLICIES_FOLDER / (config.file_name().removesuffix(".json") + ".zip")


def sb3_model(trainer: BatchTrainer, index: int) -> Any:
    """An SB3 ``SAC`` holding agent ``index``'s actor, critics, targets and log_ent_coef.

    Built on the run's own (finished) env with the sb3 trainer's settings, so that
    ``SAC.load`` of a saved file gives the same kind of model as the sb3 trainer's.
    """
    import torch
    from stable_baselines3 import SAC

    run = trainer.runs[index]
    sac = trainer.sac
    model = SAC(
        "MlpPolicy",
        run.env,
        learning_rate=sac.learning_rate,
        buffer_size=1,  # the policy file needs no replay buffer
        learning_starts=sac.learning_starts,
        batch_size=sac.batch_size,
        gamma=sac.gamma,
        tau=sac.tau,
        policy_kwargs={"net_arch": list(sac.net_arch)},
        seed=run.config.seed,
        device="cpu",
        verbose=0,
    )
    if run.final is not None:  # stopped by its episode budget: the weights of that moment
        state, log_ent_coef = run.final
    else:
        state = trainer.agents.sb3_state(index)
        log_ent_coef = float(trainer.agents.log_ent_coef[index].detach())
    model.policy.load_state_dict(state)
    with torch.no_grad():
        model.log_ent_coef.fill_(log_ent_coef)
    return model


def save_policy(model: Any, path: Path) -> None:
    """``model.save`` to ``path`` atomically (SB3 writes a zip; renamed into place)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    temp = path.with_name(f".{path.stem}.{os.getpid()}.partial.zip")
    try:
        model.save(temp)
        os.replace(temp, path)
    except BaseException:
        temp.unlink(missing_ok=True)
        raise


def build_record(run: RunState, eval_returns: list[float], policy_file: str | None) -> RunRecord:
    """The record of a finished batched run, field for field as ``run.execute`` builds it
    (``policy_file`` relative to the sweep folder, or None)."""
    from hfbench.run import build_record

    return build_record(
        run.config,
        run.log,
        eval_returns,
        expert_steps=run.expert_steps,
        policy_steps=run.policy_steps,
        expert_policy_gap=run.expert_policy_gap,
        env_steps=run.steps_done,
        train_seconds=run.train_seconds,
        policy_file=policy_file,
    )


def execute_batch(
    configs: list[dict[str, Any]],
    out: str,
    device: str = "cpu",
    threads: int = 1,
    checkpoint_every: int = DEFAULT_CHECKPOINT_EVERY,
    progress_queue: Any = None,
    save_policies: bool = True,
) -> tuple[list[tuple[str, dict[str, Any]]], list[str]]:
    """Worker entry point: train one batch, write its run files (and policies) atomically.

    Args:
        configs: ``RunConfig.to_dict()`` of each run; all share ``precision``.
        out: Sweep folder.
        device: ``"cpu"`` or ``"cuda"``.
        threads: Torch CPU threads, >= 1.
        checkpoint_every: Env steps per run between checkpoints, >= 1.
        progress_queue: Where ``(batch id, steps done per run)`` go, or None.
        save_policies: Save each finished run's policy in SB3's format.

    Returns:
        (path, document) of each written run file, and one line per run that stopped.
    """
    from hfbench.run import evaluate

    run_configs = [RunConfig.from_dict(c) for c in configs]
    folder = Path(out)
    key = batch_id(run_configs)
    checkpoint = folder / CHECKPOINTS_FOLDER / f"{key}.pt"
    trainer = BatchTrainer(
        run_configs, device=device, precision=run_configs[0].precision, threads=threads
    )

    def report(steps: int) -> None:
        if progress_queue is not None:
            progress_queue.put((key, steps))

    try:
        trainer.train(report, checkpoint, checkpoint_every)
        written, failed = [], []
        for i, run in enumerate(trainer.runs):
            if run.error is not None:
                failed.append(f"{run.config.file_name()}: {run.error}")
                continue
            model = sb3_model(trainer, i)
            eval_returns = evaluate(model, run.config)
            policy_file = None
            if save_policies:
                path = policy_path(folder, run.config)
                save_policy(model, path)
                policy_file = str(path.relative_to(folder))
            document = build_record(run, eval_returns, policy_file).to_dict()
            path = folder / "runs" / run.config.file_name()
            write_json_atomic(path, document)
            written.append((str(path), document))
    finally:
        trainer.close()
    checkpoint.unlink(missing_ok=True)
    return written, failed


def run_batched_sweep(
    configs: list[RunConfig],
    out: Path,
    workers: int = 1,
    reporter: Reporter | None = None,
    device: str = "cpu",
    checkpoint_every: int = DEFAULT_CHECKPOINT_EVERY,
    backend: str = "local",
    address: str | None = None,
    save_policies: bool = True,
) -> BatchedSweepResult:
    """Run every config not yet complete in ``out``, batch by batch.

    Args:
        configs: The runs of the sweep (``trainer="batched"``).
        out: Sweep folder; run files go to ``out/runs/``.
        workers: Batches per (scenario, protocol) group, >= 1; each its own process when > 1.
        reporter: Progress display.
        device: ``"cpu"`` or ``"cuda"``.
        checkpoint_every: Env steps per run between checkpoints, >= 1.
        backend: ``"local"`` or ``"ray"`` (one Ray task per batch).
        address: Ray cluster address, or None for a local Ray.
        save_policies: Save each finished run's policy in SB3's format.

    Returns:
        The files written and skipped, and the runs that stopped early.
    """
    from hfbench.runner import run_path

    reporter = reporter or QuietReporter()
    result = BatchedSweepResult()
    remove_partial_files(out)
    todo = []
    for config in configs:
        path = run_path(out, config)
        if load_run(path) is not None:
            result.skipped.append(path)
        else:
            todo.append(config)
    reporter.start(len(todo), len(result.skipped), sum(c.steps for c in todo))
    batches = split_batches(todo, workers)
    cores = os.cpu_count() or 1
    threads = max(1, cores // max(1, len(batches)))
    try:
        if backend == "ray" and batches:
            from hfbench.batched_ray import run_batches_on_ray

            run_batches_on_ray(
                batches, out, address, reporter, result, device, checkpoint_every, save_policies
            )
        elif len(batches) == 1:
            _run_in_process(
                batches[0], out, reporter, result, device, threads, checkpoint_every, save_policies
            )
        elif batches:
            _run_in_pool(
                batches, out, reporter, result, device, threads, checkpoint_every, save_policies
            )
    finally:
        reporter.close()
    return result


def _collect(
    result: BatchedSweepResult,
    reporter: Reporter,
    written: list[tuple[str, dict[str, Any]]],
    failed: list[str],
) -> None:
    for path, document in written:
        result.completed.append(Path(path))
        reporter.run_done(document)
    result.failed.extend(failed)


def _run_in_process(
    batch: list[RunConfig],
    out: Path,
    reporter: Reporter,
    result: BatchedSweepResult,
    device: str,
    threads: int,
    checkpoint_every: int,
    save_policies: bool,
) -> None:
    n = len(batch)

    class _Progress:
        def put(self, item: tuple[str, int]) -> None:
            reporter.advance(item[1] * n)

    written, failed = execute_batch(
        [c.to_dict() for c in batch],
        str(out),
        device,
        threads,
        checkpoint_every,
        _Progress(),
        save_policies,
    )
    _collect(result, reporter, written, failed)


def _run_in_pool(
    batches: list[list[RunConfig]],
    out: Path,
    reporter: Reporter,
    result: BatchedSweepResult,
    device: str,
    threads: int,
    checkpoint_every: int,
    save_policies: bool,
) -> None:
    from multiprocessing.managers import SyncManager

    from hfbench.runner import _child_signals, _signals_blocked, _terminate
    from hfbench.sweep import SweepInterrupted, interrupted

    context = multiprocessing.get_context("spawn")
    sizes = {batch_id(b): len(b) for b in batches}
    steps_by_batch: dict[str, int] = {}
    # Children start with SIGINT/SIGTERM blocked (the runner's rule): a Ctrl-C while they
    # import cannot print a traceback there.
    with _signals_blocked():
        manager = SyncManager(ctx=context)
        manager.start(_child_signals)
        progress_queue = manager.Queue()
        executor = ProcessPoolExecutor(
            len(batches), mp_context=context, initializer=_child_signals, max_tasks_per_child=1
        )
        pending: dict[Future, str] = {
            executor.submit(
                execute_batch,
                [c.to_dict() for c in b],
                str(out),
                device,
                threads,
                checkpoint_every,
                progress_queue,
                save_policies,
            ): batch_id(b)
            for b in batches
        }
    try:
        finished_steps = 0
        finished: set[str] = set()
        while pending:
            done, _ = wait(pending, timeout=POLL_SECONDS, return_when=FIRST_COMPLETED)
            for future in done:
                key = pending.pop(future)
                written, failed = future.result()
                steps_by_batch.pop(key, None)
                finished.add(key)
                _collect(result, reporter, written, failed)
                finished_steps += sum(d["config"]["steps"] for _, d in written)
            while True:
                try:
                    key, steps = progress_queue.get_nowait()
                except queue.Empty:
                    break
                if key not in finished:
                    steps_by_batch[key] = steps * sizes[key]
            reporter.advance(finished_steps + sum(steps_by_batch.values()))
    except KeyboardInterrupt as error:  # Ctrl-C (130) or SIGTERM (143)
        _terminate(executor, set(pending))
        raise interrupted(error, len(result.completed) + len(result.skipped)) from None
    except BrokenProcessPool:
        _terminate(executor, set(pending))
        raise SweepInterrupted(
            "a worker process died: run the same command again to resume from the last checkpoint"
        ) from None
    finally:
        executor.shutdown(wait=True, cancel_futures=True)
        manager.shutdown()
