"""``--trainer batched``: a sweep's runs grouped into batches, each one work unit.

Runs that share scenario and protocol (everything but condition and seed) form a group;
``workers`` splits each group into that many batches (``runner`` runs them in a process pool,
in this process when there is one, or on Ray). A batch checkpoints to
``DIR/checkpoints/<batch id>.pt``; rerunning the same command resumes it there. Finished runs
give the same run files as the sb3 trainer (``run.build_record``) plus their policy in SB3's
format (``DIR/policies/<run file stem>.zip``); a batch's runs are evaluated together
(``hfbench.training.batched.evaluation``), each with the episodes its own evaluation gives.
"""

from __future__ import annotations

import os
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

from hfbench.protocol.config import RunConfig
from hfbench.records.provenance import git_commit
from hfbench.records.run_record import RunRecord
from hfbench.sweep.work_units import (
    Outcome,
    ProgressQueue,
    RunFailed,
    RunOutput,
    SweepOptions,
    WorkUnit,
    one_line,
    os_error_reason,
)
from hfbench.training.batched.trainer import (
    BatchTrainer,
    RunState,
    UnusableCheckpoint,
    batch_id,
    checkpoint_globals,
)
from hfbench.training.evaluation import Evaluation

CHECKPOINTS_FOLDER = "checkpoints"
UNUSABLE_SUFFIX = ".unusable"  # a checkpoint that did not load, renamed aside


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


def camera_replay_bytes(configs: list[RunConfig]) -> int:
    """Bytes the replay buffers of a batch's ``camera`` runs take at their capacity [B]:
    per run ``replay_bytes`` of the default camera's uint8 frames (obs and next obs) at
    ``replay_capacity`` (at most ``CAMERA_BUFFER_CAP``, about 1.2 GB); 0 without camera."""
    import gymnasium as gym
    import numpy as np

    from hfbench.scenarios.render.camera import CameraConfig, replay_bytes
    from hfbench.training.sb3_run import replay_capacity

    camera = CameraConfig()
    frames = gym.spaces.Box(0, 255, (camera.height, camera.width, 3), dtype=np.uint8)
    actions = gym.spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
    return sum(
        replay_bytes(frames, actions, replay_capacity(c)) for c in configs if c.obs == "camera"
    )


def available_bytes() -> int | None:
    """``MemAvailable`` of ``/proc/meminfo`` [B], or None where it cannot be read."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def check_batchable(configs: list[RunConfig]) -> None:
    """Refuse what the batched trainer cannot train.

    Traffic scenarios train here (each run's SUMO world beyond the first in a process of its
    own, ``hfbench.scenarios.sumo.traffic_process``), and so do ``camera`` runs, through
    SB3's NatureCNN (``hfbench.training.batched.image_features``), their frames uint8 in
    the replay buffers: at most ``CAMERA_BUFFER_CAP`` transitions, about 1.2 GB, per run.

    Raises:
        UserError: The batch's camera replay buffers would not fit in the memory this
            machine has available now.
    """
    from hfbench.scenarios.common.errors import UserError

    needed = camera_replay_bytes(configs)
    available = available_bytes()
    if needed and available is not None and needed > available:
        runs = sum(c.obs == "camera" for c in configs)
        raise UserError(
            f"{runs} camera runs' replay buffers need {needed / 2**30:.1f} GiB and "
            f"{available / 2**30:.1f} GiB are available: train fewer runs at once or fewer "
            "--steps"
        )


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
        "CnnPolicy" if run.config.obs == "camera" else "MlpPolicy",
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
    state, log_ent_coef = policy_state(trainer, index)
    model.policy.load_state_dict(state)
    model.num_timesteps = run.steps_done  # the zip's num_timesteps: the run's env steps
    assert model.log_ent_coef is not None  # the entropy coefficient is learnt ("auto")
    with torch.no_grad():
        model.log_ent_coef.fill_(log_ent_coef)
    return model


def policy_state(trainer: BatchTrainer, index: int) -> tuple[dict[str, Any], float]:
    """Run ``index``'s trained policy as an SB3 ``SACPolicy.state_dict()`` and its log
    entropy coefficient: those of the step its episode budget ran out, else the agent's now."""
    run = trainer.runs[index]
    if run.final is not None:  # stopped by its episode budget: the weights of that moment
        return run.final
    agent = trainer.agent_of(index)
    return trainer.agents.sb3_state(agent), float(trainer.agents.log_ent_coef[agent].detach())


def build_record(run: RunState, evaluation: Evaluation, policy_file: str | None) -> RunRecord:
    """The record of a finished batched run, field for field as ``run.execute`` builds it
    (``policy_file`` relative to the sweep folder, or None)."""
    from hfbench.training.sb3_run import build_record

    return build_record(
        run.config,
        run.log,
        evaluation,
        expert_steps=run.expert_steps,
        policy_steps=run.policy_steps,
        expert_policy_gap=run.expert_policy_gap,
        env_steps=run.steps_done,
        train_seconds=run.train_seconds,
        policy_file=policy_file,
    )


def train_batch(
    configs: list[dict[str, Any]],
    out: str,
    device: str,
    threads: int,
    checkpoint_every: int | None,
    save_policies: bool,
    progress_queue: ProgressQueue | None,
) -> list[Outcome]:
    """Worker entry point of a batch: train it, resuming from its checkpoint; one outcome per
    run (nothing written but the checkpoint: the sweep's process writes the run files).

    Args:
        configs: ``RunConfig.to_dict()`` of each run; all share ``precision``.
        out: Sweep folder (the checkpoint is ``out/checkpoints/<batch id>.pt``).
        device: ``"cpu"`` or ``"cuda"``.
        threads: Torch CPU threads, >= 1.
        checkpoint_every: Env steps per run between checkpoints, >= 1, or None for the
            time-based default (``batched_trainer.CHECKPOINT_SECONDS``).
        save_policies: Keep each finished run's policy (SB3's zip format).
        progress_queue: Where ``(batch id, budget used over the batch's runs)`` go, or None.

    Returns:
        Per run, in order: its ``RunOutput``, or a ``RunFailed`` where it stopped early.
    """
    from hfbench.records.policies import policy_bytes, policy_file
    from hfbench.training.batched.evaluation import evaluate_batch
    from hfbench.training.evaluation import evaluate

    git_commit()  # the commit this batch trains with, before it trains
    run_configs = [RunConfig.from_dict(c) for c in configs]
    key = batch_id(run_configs)
    trainer = BatchTrainer(
        run_configs, device=device, precision=run_configs[0].precision, threads=threads
    )

    def report(used: int) -> None:
        if progress_queue is not None:
            progress_queue.put((key, used))

    outcomes: list[Outcome] = []
    checkpoint = checkpoint_path(Path(out), run_configs)
    try:
        try:
            try:
                trainer.train(report, checkpoint, checkpoint_every)
            except UnusableCheckpoint as error:  # raised before the first step is trained
                trainer.close()
                set_aside(checkpoint, str(error))
                trainer = BatchTrainer(
                    run_configs, device=device, precision=run_configs[0].precision, threads=threads
                )
                trainer.train(report, checkpoint, checkpoint_every)
        except OSError as error:  # its checkpoint could not be written: the disk is full, say
            reason = os_error_reason(error)
            return [RunFailed(c.file_name().removesuffix(".json"), reason) for c in run_configs]
        trained = [i for i, run in enumerate(trainer.runs) if run.error is None]
        # Camera policies evaluate run by run in SB3's CnnPolicy (SB3's own evaluate_policy):
        # the stacked evaluation's actors are MLPs.
        camera = run_configs[0].obs == "camera"
        models = {i: sb3_model(trainer, i) for i in trained if save_policies or camera}
        policies = {i: policy_bytes(models[i]) for i in trained if save_policies}
        if camera:
            evaluations = {i: evaluate(models[i], run_configs[i]) for i in trained}
        else:
            states = [policy_state(trainer, i)[0] for i in trained]
            for i in trained:  # their SUMO worlds and scenes go before the evaluation's
                trainer.runs[i].env.close()
            configs_trained = [run_configs[i] for i in trained]
            evaluations = dict(zip(trained, evaluate_batch(configs_trained, states), strict=True))
        for i, run in enumerate(trainer.runs):
            name = run.config.file_name()
            if run.error is not None:
                outcomes.append(RunFailed(name.removesuffix(".json"), run.error))
                continue
            policy_name = policy_file(run.config) if save_policies else None
            document = build_record(run, evaluations[i], policy_name).to_dict()
            outcomes.append(RunOutput(name, document, policies.get(i)))
    finally:
        trainer.close()
    return outcomes


def set_aside(checkpoint: Path, reason: str) -> Path:
    """Rename an unusable checkpoint to ``<name>.unusable`` (kept for a look, replacing an
    older one) and say so in one line on stderr; the batch then starts from step 0.

    Returns:
        The new name.
    """
    aside = checkpoint.with_name(checkpoint.name + UNUSABLE_SUFFIX)
    os.replace(checkpoint, aside)
    print(
        f"hfbench: warning: {one_line(reason)}; set aside as {aside.name}, its batch starts "
        "again from step 0",
        file=sys.stderr,
        flush=True,
    )
    return aside


def refuse_planted_checkpoints(units: list[WorkUnit]) -> None:
    """Refuse a sweep whose folder holds a checkpoint that names code (read, not loaded),
    links outside its folder or is no regular file (a named pipe would block the load).

    Raises:
        UserError: A unit's checkpoint names globals beyond tensors and plain types, links
            outside the checkpoints folder or is no regular file.
    """
    from hfbench.records.untrusted_files import checked_file
    from hfbench.scenarios.common.errors import UserError

    for unit in units:
        if unit.checkpoint is None or not unit.checkpoint.exists():  # a dangling link too
            continue
        checked_file(unit.checkpoint, unit.checkpoint.parent)
        names = checkpoint_globals(unit.checkpoint)
        if names:
            shown = ", ".join(names[:3]) + (", ..." if len(names) > 3 else "")
            raise UserError(
                f"{unit.checkpoint} would run code when loaded ({shown}); it was not loaded "
                "and nothing was trained: delete it if you did not plant it"
            )


def checkpoint_path(out: Path, configs: list[RunConfig]) -> Path:
    """Where the batch of ``configs`` checkpoints: ``out/checkpoints/<batch id>.pt``."""
    return out / CHECKPOINTS_FOLDER / f"{batch_id(configs)}.pt"


def batch_units(
    todo: list[RunConfig], out: Path, workers: int, options: SweepOptions
) -> list[WorkUnit]:
    """The batches of ``todo`` as work units, torch's threads shared out among them.

    Args:
        todo: Runs still to do (``trainer="batched"``).
        out: Sweep folder.
        workers: Batches per (scenario, protocol) group, >= 1.
        options: Device, checkpoint interval and whether to keep policies.
    """
    batches = split_batches(todo, workers)
    local = options.backend == "local"
    threads = max(1, (os.cpu_count() or 1) // max(1, len(batches))) if local else 1
    every = options.checkpoint_every
    units = [
        WorkUnit(
            key=batch_id(batch),
            function=train_batch,
            args=(
                [c.to_dict() for c in batch],
                str(out),
                options.device,
                threads,
                every,
                options.save_policy,
            ),
            runs=len(batch),
            budget=sum(c.budget for c in batch),
            checkpoint=checkpoint_path(out, batch),
        )
        for batch in batches
    ]
    refuse_planted_checkpoints(units)
    return units
