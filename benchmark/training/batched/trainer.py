"""The batched trainer: every run of a batch (same scenario and protocol, any conditions and
seeds) trained together in one process by one ``BatchedSAC``.

Each run keeps its own env, expert, schedule, counters and episode log, with
``FeedbackSAC``'s semantics (``hfbench.training.feedback_sac``): the expert acts on the
schedule's steps
and its executed action goes into that run's buffer, it observes the policy's steps, and it
is reset at each episode start. The order of events per step is SB3's
(``OffPolicyAlgorithm.collect_rollouts``): choose the action, step the env (reset at an
episode end), record the episode, store the transition, then one gradient step once more
than ``learning_starts`` steps are done.

Checkpoints (``save_checkpoint``) hold the agents' full state and every executed action;
resuming resets each env with its seed and replays those actions (and the expert's calls),
which restores env, expert and their random streams exactly without pickling either. A
checkpoint holds tensors and plain types only and loads with ``weights_only=True``: it
comes from a results folder and is not trusted (``SECURITY.md``); one that does not load
or does not fit raises ``UnusableCheckpoint``, and one that names other globals is found
by ``checkpoint_globals`` before anything loads it.
"""

from __future__ import annotations

import hashlib
import pickle
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from hfbench.oracles.experts.expert import Expert
from hfbench.protocol.builders import make_env, make_expert
from hfbench.protocol.config import BudgetUnit, RunConfig
from hfbench.protocol.feedback import FeedbackSchedule
from hfbench.protocol.seeds import expert_rng
from hfbench.records.held_signals import stop_signals_held
from hfbench.records.run_record import EpisodeLog
from hfbench.scenarios.common.atomic_file import atomic_open
from hfbench.training.batched.sac import AgentSpaces, BatchedSAC
from hfbench.training.feedback_sac import TRAJECTORY_STRIDE
from hfbench.training.sb3_run import replay_capacity

CHECKPOINT_VERSION = 2
# Without --checkpoint-every a batch checkpoints after this much training time [s]: a step
# count would mean seconds for a small pendulum batch and most of an hour for 25 latent runs.
CHECKPOINT_SECONDS = 300.0
PROGRESS_EVERY = 200  # env steps between progress reports


class UnusableCheckpoint(RuntimeError):
    """A checkpoint that cannot be resumed: truncated, corrupt, or not of this batch."""


class CheckpointMismatch(UnusableCheckpoint):
    """A checkpoint's replay did not reproduce the recorded run (code or env changed)."""


def checkpoint_globals(path: Path) -> list[str]:
    """The globals a checkpoint's pickle names beyond what ``torch.load(weights_only=True)``
    allows (``torch.serialization.get_unsafe_globals_in_checkpoint``): a checkpoint of the
    suite names none, so any name is code planted in it. Read without unpickling.

    Returns:
        ``module.name`` of each such global; empty also where the file is not a readable
        torch zip (then it is only unusable: ``load_checkpoint`` says so).
    """
    try:
        return sorted(torch.serialization.get_unsafe_globals_in_checkpoint(path))
    except (RuntimeError, ValueError, OSError, EOFError, KeyError):
        return []


def _plain(value: Any) -> Any:
    """``value`` with numpy scalars and arrays made Python numbers and tensors, so that
    ``torch.load(weights_only=True)`` reads it back."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return type(value)(_plain(v) for v in value)
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return torch.from_numpy(value.copy())
    return value


def _os_error(error: BaseException, path: Path) -> OSError | None:
    """The ``OSError`` behind an error of writing ``path`` (a full disk makes ``torch.save``
    raise ``RuntimeError`` with the ``OSError`` as its context), naming ``path``."""
    cause: BaseException | None = error
    while cause is not None:
        if isinstance(cause, OSError):
            return OSError(cause.errno, cause.strerror or str(cause), cause.filename or str(path))
        cause = cause.__cause__ or cause.__context__
    return None


def _pose(info: dict[str, Any]) -> list[float] | None:
    pose = info.get("pose")
    return None if pose is None else [round(float(pose[0]), 2), round(float(pose[1]), 2)]


@dataclass
class RunState:
    """One run of the batch: its env, expert and bookkeeping.

    Attributes:
        config: The run.
        env: Its training env (a new one per run).
        expert: Its expert, or None for ``sac``.
        schedule: When the expert acts.
        expert_rng: The expert's noise (reset at every episode start).
        obs: The current observation.
        log: Finished episodes.
        expert_steps: Steps on which the expert's action was executed.
        policy_steps: Steps on which the policy's (or warm-up random) action was executed.
        expert_policy_gap: Sum over expert steps of |expert - policy| in action dimension 0.
        error: Why the run stopped early, or None while it trains.
        done_at: Env steps the run took when its episode budget ran out, or None.
        final: The agent's SB3 policy state and log entropy coefficient at ``done_at``.
        train_seconds: Training wall time of the run so far [s].
    """

    config: RunConfig
    env: Any
    expert: Expert | None
    schedule: FeedbackSchedule
    expert_rng: np.random.Generator
    obs: np.ndarray = field(default_factory=lambda: np.zeros(0))
    log: EpisodeLog = field(default_factory=EpisodeLog)
    expert_steps: int = 0
    policy_steps: int = 0
    expert_policy_gap: float = 0.0
    error: str | None = None
    done_at: int | None = None
    final: tuple[dict[str, Any], float] | None = None
    train_seconds: float = 0.0
    episode_return: float = 0.0
    episode_length: int = 0
    episode_start: int = 0
    expert_at_start: int = 0
    trajectory: list[list[float]] = field(default_factory=list)

    BOOKKEEPING = (
        "expert_steps",
        "policy_steps",
        "expert_policy_gap",
        "error",
        "done_at",
        "final",
        "train_seconds",
        "episode_return",
        "episode_length",
        "episode_start",
        "expert_at_start",
        "trajectory",
    )

    def bookkeeping(self) -> dict[str, Any]:
        """Counters, episode log and the running episode (what a checkpoint keeps)."""
        return {"log": self.log.__dict__, **{n: getattr(self, n) for n in self.BOOKKEEPING}}

    def restore(self, saved: dict[str, Any]) -> None:
        """Inverse of ``bookkeeping``.

        Raises:
            KeyError: ``saved`` lacks a field or holds one that ``bookkeeping`` does not.
        """
        if set(saved) != {"log", *self.BOOKKEEPING}:
            raise KeyError(f"bookkeeping fields {sorted(set(saved) ^ {'log', *self.BOOKKEEPING})}")
        self.log = EpisodeLog(**saved["log"])
        for name in self.BOOKKEEPING:
            setattr(self, name, saved[name])

    @property
    def stopped(self) -> bool:
        """The run takes no more steps: it failed or its episode budget ran out."""
        return self.error is not None or self.done_at is not None

    @property
    def steps_done(self) -> int:
        """Env steps the run took (its budget, or fewer with an episode budget)."""
        return self.config.steps if self.done_at is None else self.done_at

    def choose(self, step: int, action: np.ndarray, scaled: np.ndarray) -> tuple:
        """The executed action and the buffer's (scaled) action of env step ``step``.

        As ``FeedbackSAC._sample_action``: the expert's clipped action on its steps (the gap
        measured against the policy's ``action``), the policy's otherwise; the expert
        watches the policy's steps of the window.
        """
        env = self.env.unwrapped
        if self.expert is None or step >= self.schedule.window:
            self.policy_steps += 1
            return None, scaled
        if not self.schedule.expert_acts(step):
            self.expert.observe(env)
            self.policy_steps += 1
            return None, scaled
        space = self.env.action_space
        expert_action = np.clip(
            np.asarray(self.expert.act(env), dtype=np.float64), space.low, space.high
        )
        executed = expert_action.astype(space.dtype)
        self.expert_policy_gap += float(abs(executed[0] - action[0]))
        self.expert_steps += 1
        return executed, None

    def record(self, step: int, reward: float, done: bool, info: dict[str, Any]) -> None:
        """``EpisodeRecorder._on_step`` for this run (``step`` is 0-based)."""
        self.episode_return += float(np.float32(reward))  # SB3's VecEnv keeps rewards float32
        self.episode_length += 1
        pose = _pose(info)
        if pose is not None and (self.episode_length - 1) % TRAJECTORY_STRIDE == 0:
            self.trajectory.append(pose)
        if done:
            if pose is not None:
                self.trajectory.append(pose)
            log = self.log
            log.returns.append(self.episode_return)
            log.lengths.append(self.episode_length)
            log.start_steps.append(self.episode_start)
            log.expert_steps.append(self.expert_steps - self.expert_at_start)
            log.successes.append(bool(info.get("lap_completed", False)))
            log.trajectories.append(self.trajectory)
            self.episode_return, self.episode_length, self.trajectory = 0.0, 0, []
            self.episode_start = step + 1
            self.expert_at_start = self.expert_steps
            if self.expert is not None:
                self.expert.reset(self.expert_rng)


def batch_id(configs: list[RunConfig]) -> str:
    """Content hash of the batch's runs (16 hex digits), in the order given."""
    text = ",".join(c.run_id() for c in configs)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


class BatchTrainer:
    """Trains the runs of one batch together.

    Args:
        configs: The runs; all share scenario, steps and SAC hyper-parameters.
        device: Where networks and buffers live.
        precision: ``"fp32"`` or ``"bf16"``.
        threads: Torch CPU threads of this process, >= 1.

    Raises:
        ValueError: The runs do not share what a batch must share.
    """

    def __init__(
        self,
        configs: list[RunConfig],
        device: torch.device | str = "cpu",
        precision: str = "fp32",
        threads: int = 1,
    ) -> None:
        first = configs[0]
        for c in configs:
            if (c.scenario, c.steps, c.sac, c.obs, c.net) != (
                first.scenario,
                first.steps,
                first.sac,
                first.obs,
                first.net,
            ):
                raise ValueError("a batch needs one scenario, budget, observation and SAC config")
        torch.set_num_threads(threads)
        self.configs = configs
        self.steps = first.steps
        self.sac = first.sac
        self.runs = [self._make_run(c) for c in configs]
        self.latent = None
        if first.obs == "latent":
            from hfbench.training.batched.latent_batch import BatchedLatent

            self.latent = BatchedLatent([r.env for r in self.runs], device)
            codes = self.latent.encode([self.latent.frame(i) for i in range(len(self.runs))])
            for run, code in zip(self.runs, codes, strict=True):
                run.obs = code
        env = self.runs[0].env
        space = env.action_space
        observations = env.observation_space
        image = observations.shape if observations.dtype == np.uint8 else None  # camera
        spaces = AgentSpaces(
            int(np.prod(observations.shape)), space.low.copy(), space.high.copy(), image
        )
        self.agents = BatchedSAC(
            spaces,
            [c.seed for c in configs],
            self.sac,
            buffer_size=replay_capacity(first),
            device=device,
            precision=precision,
        )
        self.low = space.low.astype(np.float32)
        self.high = space.high.astype(np.float32)
        self.executed = np.zeros((len(configs), self.steps, spaces.act_dim), dtype=np.float32)
        # The runs still training, in agent order: agent k of ``self.agents`` is run live[k].
        self.live = list(range(len(configs)))
        self.step = 0
        self.train_seconds = 0.0

    @staticmethod
    def _make_run(config: RunConfig) -> RunState:
        env = make_env(config)
        # As run.train: the first reset and the warm-up sampler carry the run's seed.
        obs, _ = env.reset(seed=config.seed)
        env.action_space.seed(config.seed)
        expert = make_expert(config, env)
        rng = expert_rng(config.seed)
        if expert is not None:
            expert.reset(rng)
        schedule = FeedbackSchedule(
            window=config.feedback_steps, period=config.period, acts=config.expert_acts
        )
        return RunState(config, env, expert, schedule, rng, obs=np.asarray(obs))

    # ------------------------------------------------------------------ stepping

    def _proposed_actions(self, step: int) -> np.ndarray:
        if step < self.sac.learning_starts:
            return np.stack([r.env.action_space.sample() for r in self.runs]).astype(np.float32)
        proposed = np.zeros((len(self.runs), self.agents.spaces.act_dim), dtype=np.float32)
        live_obs = np.stack([self.runs[i].obs for i in self.live]).astype(np.float32)
        proposed[self.live] = self.agents.act(live_obs)
        return proposed

    def budget_used(self) -> int:
        """The runs' budgets used so far, summed in their unit (``RunConfig.budget_unit``):
        episodes ended (at most each run's budget) or env steps."""
        used = 0
        for run in self.runs:
            steps = run.config.budget_unit is BudgetUnit.STEPS
            used += min(self.step if steps else len(run.log.returns), run.config.budget)
        return used

    def agent_of(self, run: int) -> int:
        """The index in ``self.agents`` of a run that still trains (``run`` indexes runs)."""
        return self.live.index(run)

    def _scale(self, action: np.ndarray) -> np.ndarray:
        return 2.0 * ((action - self.low) / (self.high - self.low)) - 1.0

    def _unscale(self, scaled: np.ndarray) -> np.ndarray:
        return self.low + 0.5 * (scaled + 1.0) * (self.high - self.low)

    def _env_step(self, step: int, replay: bool = False) -> tuple[np.ndarray, ...] | None:
        """Step every live run's env once; returns the transitions to store (None in replay)."""
        proposed = self._proposed_actions(step) if not replay else None
        if replay and step < self.sac.learning_starts:
            for r in self.runs:
                r.env.action_space.sample()  # the warm-up sampler's stream, as it was used
        n = len(self.runs)
        obs = np.zeros((n, self.agents.spaces.obs_dim), dtype=np.float32)
        next_obs = np.zeros_like(obs)
        buffer_actions = np.zeros((n, self.agents.spaces.act_dim), dtype=np.float32)
        rewards = np.zeros(n, dtype=np.float32)
        terminated = np.zeros(n, dtype=bool)
        latent = None if replay else self.latent
        frames: list[tuple[np.ndarray, float]] = []
        slots: list[tuple[int, bool]] = []  # per frame: (run, whether after a reset)
        for i, run in enumerate(self.runs):
            if run.stopped:
                continue
            if replay:
                action = self.executed[i, step]
                expert_action, _ = run.choose(step, action, action)
                if expert_action is not None and not np.array_equal(expert_action, action):
                    raise CheckpointMismatch(
                        f"{run.config.file_name()}: replayed expert action differs at step {step}"
                    )
                executed = action
            else:
                assert proposed is not None  # proposed above unless replaying
                action = proposed[i]
                if not np.isfinite(action).all():
                    run.error = f"the policy's action is not finite at step {step}"
                    continue
                scaled = self._scale(action)
                expert_action, buffer_action = run.choose(step, action, scaled)
                if expert_action is None:
                    executed = self._unscale(buffer_action)  # SB3 executes unscale(scale(a))
                else:
                    executed, buffer_action = expert_action, self._scale(expert_action)
                self.executed[i, step] = executed
                buffer_actions[i] = buffer_action
            obs[i] = run.obs.reshape(-1)
            new_obs, reward, term, trunc, info = run.env.step(executed)
            next_obs[i] = np.asarray(new_obs).reshape(-1)  # the final observation at an end
            rewards[i], terminated[i] = reward, term
            if latent is not None:
                frames.append(latent.frame(i))
                slots.append((i, False))
            if term or trunc:
                new_obs, _ = run.env.reset()
                if latent is not None:
                    frames.append(latent.frame(i))
                    slots.append((i, True))
            run.obs = np.asarray(new_obs)
            run.record(step, float(reward), bool(term or trunc), info)
            budget = run.config.episodes
            if budget is not None and len(run.log.returns) >= budget and not replay:
                # As EpisodeRecorder's False: SB3 stops before storing this step or updating.
                run.done_at = step + 1
                k = self.agent_of(i)
                run.final = (self.agents.sb3_state(k), float(self.agents.log_ent_coef[k].detach()))
        if replay:
            return None
        if latent is not None and frames:
            codes = latent.encode(frames)  # one forward for every run's frames of this step
            for (i, after_reset), code in zip(slots, codes, strict=True):
                if not after_reset:
                    next_obs[i] = code
                self.runs[i].obs = code  # the reset's frame comes after the step's
        rows = self.live
        return obs[rows], buffer_actions[rows], rewards[rows], next_obs[rows], terminated[rows]

    def _drop_stopped(self) -> None:
        """Take the runs that stopped out of the batch's agents: stopped runs take no more
        updates (with episode budgets runs stop at different steps)."""
        keep = [k for k, i in enumerate(self.live) if not self.runs[i].stopped]
        if len(keep) == len(self.live):
            return
        if keep:
            self.agents.retain(keep)
        self.live = [self.live[k] for k in keep]

    def train_step(self) -> None:
        """One env step of every run, then (after the warm-up) one update of every agent."""
        transition = self._env_step(self.step)
        assert transition is not None
        self.agents.replay_buffer.add(*transition)  # a run stopped on this step: unused
        self._drop_stopped()
        self.step += 1
        if self.live and self.step > self.sac.learning_starts:
            self.agents.update()

    def train(
        self,
        progress: Callable[[int], None] | None = None,
        checkpoint: Path | None = None,
        checkpoint_every: int | None = None,
    ) -> None:
        """Train to the budget, resuming from ``checkpoint`` where it exists.

        Args:
            progress: Called with ``budget_used()`` once before the first step (what was
                resumed), then every few hundred steps.
            checkpoint: File of the batch's checkpoint, or None for none. Written every
                ``checkpoint_every`` steps and once more when training ends, so that a stop
                during the evaluation that follows trains nothing again.
            checkpoint_every: Env steps per run between checkpoints, >= 1, or None for one
                every ``CHECKPOINT_SECONDS`` of training.
        """
        if checkpoint is not None and checkpoint.exists():
            self.load_checkpoint(checkpoint)
        if progress is not None:
            progress(self.budget_used())
        start = time.perf_counter() - self.train_seconds
        saved_at = self.train_seconds
        saved_step = self.step
        while self.step < self.steps and not all(r.stopped for r in self.runs):
            self.train_step()
            self.train_seconds = time.perf_counter() - start
            for run in self.runs:
                if not run.stopped or run.done_at == self.step:
                    run.train_seconds = self.train_seconds
            if progress is not None and self.step % PROGRESS_EVERY == 0:
                progress(self.budget_used())
            if checkpoint_every is None:
                due = self.train_seconds - saved_at >= CHECKPOINT_SECONDS
            else:
                due = self.step % checkpoint_every == 0
            if checkpoint is not None and due and self.step < self.steps:
                self.save_checkpoint(checkpoint)
                saved_at, saved_step = self.train_seconds, self.step
        if checkpoint is not None and self.step > saved_step:
            try:
                self.save_checkpoint(checkpoint)
            except OSError as error:  # the last periodic checkpoint is still whole
                print(
                    f"hfbench: warning: the final checkpoint {checkpoint} was not written "
                    f"({error.strerror or error}); a stop during evaluation would train again "
                    f"from step {saved_step}",
                    file=sys.stderr,
                    flush=True,
                )

    # ------------------------------------------------------------------ checkpoints

    def save_checkpoint(self, path: Path) -> None:
        """Write the batch's state atomically (temp file, fsync, rename): tensors and plain
        types only, which ``torch.load(weights_only=True)`` reads.

        Raises:
            OSError: It cannot be written, naming ``path`` (also where torch's writer
                raised ``RuntimeError`` for a full disk).
        """
        state = {
            "version": CHECKPOINT_VERSION,
            "batch_id": batch_id(self.configs),
            "step": self.step,
            "train_seconds": self.train_seconds,
            "live": list(self.live),
            "agents": self.agents.state_dict(),
            "executed": torch.from_numpy(self.executed[:, : self.step].copy()),
            "runs": [_plain(r.bookkeeping()) for r in self.runs],
            "obs": [torch.from_numpy(np.asarray(r.obs, dtype=np.float32)) for r in self.runs],
        }
        try:
            with stop_signals_held(), atomic_open(path) as f:
                torch.save(state, f)
        except (RuntimeError, OSError) as error:  # OSError: the flush or fsync of the file
            os_error = _os_error(error, path)
            if os_error is None:
                raise
            raise os_error from None

    def load_checkpoint(self, path: Path) -> None:
        """Continue from a checkpoint: replay the envs, then restore everything else. After
        a raise the envs have been stepped: build a new trainer to start afresh.

        Raises:
            UnusableCheckpoint: It does not load with ``weights_only=True`` (truncated,
                corrupt, not a checkpoint) or its content does not fit this batch.
            CheckpointMismatch: It belongs to another batch or its replay diverges.
        """
        try:
            # weights_only: tensors and plain types only; a pickled object is refused.
            state = torch.load(path, weights_only=True)
        except (pickle.UnpicklingError, RuntimeError, EOFError, ValueError, KeyError) as error:
            reason = " ".join(str(error).split())[:120] or type(error).__name__
            raise UnusableCheckpoint(f"{path} does not load ({reason})") from None
        try:
            self._resume(path, state)
        except UnusableCheckpoint:
            raise
        except (KeyError, IndexError, TypeError, ValueError, AttributeError, RuntimeError) as error:
            raise UnusableCheckpoint(
                f"{path} does not fit this batch ({type(error).__name__}: {error})"
            ) from None

    def _resume(self, path: Path, state: Any) -> None:
        if not isinstance(state, dict):
            raise UnusableCheckpoint(f"{path} is not a checkpoint")
        if state["version"] != CHECKPOINT_VERSION or state["batch_id"] != batch_id(self.configs):
            raise CheckpointMismatch(f"{path} is not a checkpoint of this batch")
        steps = state["step"]
        if not isinstance(steps, int) or not 0 <= steps <= self.steps:
            raise UnusableCheckpoint(f"{path}: its step {steps!r} is not in 0..{self.steps}")
        self.executed[:, :steps] = state["executed"].numpy()
        for r, saved in zip(self.runs, state["runs"], strict=True):
            # Stopped runs need no replay: nothing of their env is used again.
            r.error, r.done_at = saved["error"], saved["done_at"]
        for step in range(steps):
            self._env_step(step, replay=True)
        for r, saved, obs in zip(self.runs, state["runs"], state["obs"], strict=True):
            if self.latent is not None:
                r.obs = obs.numpy()  # the replay renders no frames: the saved encodings
            elif not r.stopped and not np.array_equal(
                np.asarray(r.obs, dtype=np.float32), obs.numpy()
            ):
                raise CheckpointMismatch(
                    f"{path}: the replayed env of {r.config.file_name()} diverged"
                )
            r.restore(saved)
        self.live = list(state["live"])
        if self.live and len(self.live) < self.agents.n:
            self.agents.retain(self.live)
        if self.live:
            self.agents.load_state_dict(state["agents"])
        self.step = steps
        self.train_seconds = state["train_seconds"]

    def close(self) -> None:
        """Close every env."""
        for r in self.runs:
            r.env.close()
