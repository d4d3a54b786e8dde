"""One training run: build env and expert, train FeedbackSAC, evaluate, return the record."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.utils import set_random_seed

from hfbench.protocol.builders import make_env, make_expert
from hfbench.protocol.config import RunConfig
from hfbench.protocol.feedback import FeedbackSchedule
from hfbench.protocol.seeds import expert_rng
from hfbench.records.provenance import git_commit, machine, package_versions
from hfbench.records.run_record import EpisodeLog, RunRecord, RunSummary
from hfbench.records.transitions import TransitionLog, TransitionRecorder, write_transitions
from hfbench.training import session_checkpoint
from hfbench.training.evaluation import Evaluation, evaluate
from hfbench.training.feedback_sac import EpisodeRecorder, FeedbackSAC

if TYPE_CHECKING:
    from hfbench.human.session import HumanSession


def replay_capacity(config: RunConfig) -> int:
    """A run's replay capacity [transitions], for both trainers: ``sac.buffer_size`` up to
    its budget, and for ``camera`` at most ``CAMERA_BUFFER_CAP`` (about 1.2 GB of frames)."""
    capacity = min(config.sac.buffer_size, config.steps)
    if config.obs == "camera":
        from hfbench.scenarios.render.camera import CAMERA_BUFFER_CAP

        capacity = min(capacity, CAMERA_BUFFER_CAP)
    return capacity


def train(
    config: RunConfig,
    progress: Callable[[int], None] | None = None,
    record_expert_actions: bool = False,
    tensorboard_dir: str | None = None,
    human: HumanSession | None = None,
    record_transitions: bool = False,
    checkpoint: Path | None = None,
) -> tuple[FeedbackSAC, EpisodeLog, float]:
    """Train one run.

    Args:
        config: The run.
        progress: Called with the env steps done so far, every few hundred steps.
        record_expert_actions: Keep (step, action) of every expert step in
            ``model.expert_log`` (for tests).
        tensorboard_dir: Write TensorBoard logs through SB3's logger there, or None.
        human: A person gives the feedback through this session instead of the simulated
            human: the env runs at real time and every step is recorded.
        record_transitions: Keep every executed step in ``model.transition_log`` (a
            ``transitions.TransitionLog`` in the model's spaces: SB3 may transpose images).
        checkpoint: A folder (``hfbench.training.session_checkpoint``): where an interrupted
            run (``KeyboardInterrupt``) saves its model, buffer and counters before the
            interruption goes on, and, when one is there, what the run resumes from.

    Returns:
        The trained model, its episode log and the training wall time [s].
    """
    torch.set_num_threads(config.sac.torch_threads)
    set_random_seed(config.seed)
    env = make_env(config)
    env.reset(seed=config.seed)
    env.action_space.seed(config.seed)
    expert = make_expert(config, env)
    schedule = FeedbackSchedule(
        window=config.feedback_steps, period=config.period, acts=config.expert_acts
    )
    if human is not None:
        env, expert = human.attach(env, schedule.expert_acts)
    sac = config.sac
    buffer_size = replay_capacity(config)
    model = FeedbackSAC(
        "CnnPolicy" if config.obs == "camera" else "MlpPolicy",
        env,
        expert=expert,
        schedule=schedule,
        expert_rng=expert_rng(config.seed),
        record_expert_actions=record_expert_actions,
        learning_rate=sac.learning_rate,
        buffer_size=buffer_size,
        learning_starts=sac.learning_starts,
        batch_size=sac.batch_size,
        gamma=sac.gamma,
        tau=sac.tau,
        policy_kwargs={"net_arch": list(sac.net_arch)},
        seed=config.seed,
        device="cpu",
        verbose=0,
        tensorboard_log=tensorboard_dir,
    )
    if tensorboard_dir is None:
        # SB3's default logger makes an empty folder in the temp directory for every run.
        model.set_logger(Logger(folder=None, output_formats=[]))
    log = EpisodeLog()
    done = 0
    if checkpoint is not None and session_checkpoint.exists(checkpoint):
        log = session_checkpoint.restore(checkpoint, model)
        done = model.num_timesteps
    recorder = EpisodeRecorder(log, progress, max_episodes=config.episodes, start=done)
    recorder.expert_at_start = model.expert_steps
    callbacks: list[BaseCallback] = [recorder]
    if record_transitions:
        model.transition_log = TransitionLog(model.observation_space, model.action_space)  # type: ignore[arg-type]
        # First, so it reads the step before EpisodeRecorder resets the expert at an episode end.
        callbacks.insert(0, TransitionRecorder(model.transition_log))
    start = time.perf_counter()
    try:
        model.learn(
            total_timesteps=config.steps - done,  # SB3 adds num_timesteps when resuming
            callback=callbacks,
            reset_num_timesteps=done == 0,
            tb_log_name=config.file_name().removesuffix(".json"),
        )
    except KeyboardInterrupt:
        if checkpoint is not None:
            session_checkpoint.save(checkpoint, model, log)
        raise
    return model, log, time.perf_counter() - start


def summarize_episodes(log: EpisodeLog, feedback_steps: int) -> tuple[float | None, float | None]:
    """The training returns a leaderboard keeps apart (docs/design-notes.md, Metrics).

    Returns:
        The mean return over all finished training episodes (the paper's metric) and over
        episodes that started after the feedback window (None where there are none).
    """
    returns = np.asarray(log.returns, dtype=np.float64)
    after = np.asarray(log.start_steps) >= feedback_steps
    return (
        float(returns.mean()) if returns.size else None,
        float(returns[after].mean()) if after.any() else None,
    )


def build_record(
    config: RunConfig,
    log: EpisodeLog,
    evaluation: Evaluation,
    expert_steps: int,
    policy_steps: int,
    expert_policy_gap: float,
    env_steps: int,
    train_seconds: float,
    policy_file: str | None,
) -> RunRecord:
    """The record of a finished run, for every trainer.

    Args:
        config: The run.
        log: Its training episodes.
        evaluation: The deterministic policy's evaluation episodes
            (``hfbench.training.evaluation.evaluate``).
        expert_steps: Steps the expert's action was executed.
        policy_steps: Steps the policy's (or warm-up random) action was executed.
        expert_policy_gap: Sum over expert steps of |expert - policy| steering.
        env_steps: Env steps trained.
        train_seconds: Training wall time [s].
        policy_file: The saved policy relative to the sweep folder, or None.
    """
    train_mean, post_window_mean = summarize_episodes(log, config.feedback_steps)
    eval_returns = list(evaluation.returns)
    return RunRecord(
        run_id=config.run_id(),
        protocol_id=config.protocol_id(),
        scenario=config.scenario,
        condition=config.condition,
        seed=config.seed,
        config=config,
        versions=package_versions(),
        machine=machine(),
        git_commit=git_commit(),
        episodes=log,
        summary=RunSummary(
            train_mean_return=train_mean,
            post_window_mean_return=post_window_mean,
            episodes=len(log.returns),
            eval_mean_return=float(np.mean(eval_returns)) if eval_returns else None,
            expert_steps=expert_steps,
            policy_steps=policy_steps,
            expert_policy_gap=expert_policy_gap / expert_steps if expert_steps else None,
        ),
        eval_returns=eval_returns,
        eval_lengths=list(evaluation.lengths),
        eval_successes=list(evaluation.successes),
        eval_mean_abs_lateral=(
            None if evaluation.mean_abs_lateral is None else list(evaluation.mean_abs_lateral)
        ),
        policy_file=policy_file,
        wall_seconds=train_seconds,
        steps_per_second=env_steps / train_seconds if train_seconds > 0 else None,
    )


def execute(
    config: RunConfig,
    progress: Callable[[int], None] | None = None,
    tensorboard_dir: str | None = None,
    human: HumanSession | None = None,
    transitions_file: Path | None = None,
    keep_policy: Callable[[FeedbackSAC], str] | None = None,
    checkpoint: Path | None = None,
) -> RunRecord:
    """Train and evaluate one run; the record of its run file.

    Args:
        config: The run.
        progress: Called with the env steps done so far.
        tensorboard_dir: TensorBoard log folder, or None.
        human: A person's session (the record gets a ``"human"`` entry,
            ``HumanSession.summary()``), or None.
        transitions_file: Write every executed step there (``transitions.TransitionLog``),
            or None to keep none.
        keep_policy: Saves the trained model and returns its ``policy_file``
            (``hfbench.records.policies``); None keeps no policy (``"policy_file": null``).
        checkpoint: Where an interrupted run saves itself and resumes from (``train``).
    """
    model, log, train_seconds = train(
        config,
        progress,
        tensorboard_dir=tensorboard_dir,
        human=human,
        record_transitions=transitions_file is not None,
        checkpoint=checkpoint,
    )
    if transitions_file is not None and model.transition_log is not None:
        write_transitions(transitions_file, model.transition_log)
    policy = keep_policy(model) if keep_policy is not None else None
    record = build_record(
        config,
        log,
        evaluate(model, config),
        expert_steps=model.expert_steps,
        policy_steps=model.policy_steps,
        expert_policy_gap=model.expert_policy_gap,
        env_steps=model.num_timesteps,
        train_seconds=train_seconds,
        policy_file=policy,
    )
    if human is not None:
        record.extras["human"] = human.summary()
    return record
