"""SAC with expert feedback: Stable-Baselines3's SAC whose executed action is the expert's on
the schedule's steps. Every executed transition, the expert's included, goes into the replay
buffer as it was executed (paper, section 4)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, cast

import numpy as np
from gymnasium import spaces
from stable_baselines3 import SAC
from stable_baselines3.common.callbacks import BaseCallback

from hfbench.oracles.experts.expert import Expert, ExpertCommand
from hfbench.protocol.feedback import FeedbackSchedule
from hfbench.records.run_record import EpisodeLog
from hfbench.records.transitions import TransitionLog
from hfbench.scenarios.common.errors import UserError

TRAJECTORY_STRIDE = 5  # keep every 5th ego pose of an episode [steps]


class NonFiniteAction(UserError):
    """The policy proposed a NaN or infinite action (it diverged): the run stops."""


class FeedbackSAC(SAC):
    """SB3 SAC with an expert acting on the steps ``schedule`` selects.

    Args:
        *args: As for ``stable_baselines3.SAC``.
        expert: The expert, or None for plain SAC (then this class *is* SB3's SAC).
        schedule: Which env steps are the expert's.
        expert_rng: Generator for the expert's noise, reset at each episode start.
        **kwargs: As for ``stable_baselines3.SAC``.

    Attributes:
        expert_steps: Steps on which the expert's action was executed.
        policy_steps: Steps on which the policy's (or warm-up random) action was executed.
        expert_policy_gap: Sum over expert steps of |expert - policy| in the first action
            dimension (steering for driving), in env action units.
        expert_log: When ``record_expert_actions`` is set, (step, executed action) pairs.
        last_step_expert: Whether the action of the last sampled step was the expert's.
        last_expert_command: The expert's command (raw and encoded) of that step, when the
            expert keeps one (``last_command``); read by ``transitions.TransitionRecorder``.
        transition_log: Every executed step, when the run records transitions; else None.
    """

    def __init__(
        self,
        *args: Any,
        expert: Expert | None = None,
        schedule: FeedbackSchedule | None = None,
        expert_rng: np.random.Generator | None = None,
        record_expert_actions: bool = False,
        **kwargs: Any,
    ) -> None:
        super().__init__(*args, **kwargs)
        self.expert = expert
        self.schedule = schedule or FeedbackSchedule(window=0)
        self.expert_rng = expert_rng or np.random.default_rng(0)
        self.record_expert_actions = record_expert_actions
        self.expert_steps = 0
        self.policy_steps = 0
        self.expert_policy_gap = 0.0
        self.expert_log: list[tuple[int, np.ndarray]] = []
        self.last_step_expert = False  # whether the last sampled action was the expert's
        self.last_expert_command: ExpertCommand | None = None  # that step's raw and encoded
        self.transition_log: TransitionLog | None = None  # every step, when recording
        if self.expert is not None:
            self.expert.reset(self.expert_rng)

    # Overrides BaseAlgorithm._excluded_save_params (SB3 2.9): a saved FeedbackSAC is a plain
    # SAC zip (``SAC.load`` needs no hfbench objects to unpickle, and
    # ``records.pickle_scan`` finds SB3's own globals only).
    def _excluded_save_params(self) -> list[str]:
        own = ["expert", "schedule", "expert_rng", "expert_log", "last_expert_command"]
        return [*super()._excluded_save_params(), *own, "transition_log"]

    def _non_finite(self) -> NonFiniteAction:
        return NonFiniteAction(f"the policy's action is not finite at step {self.num_timesteps}")

    # Overrides SAC.train (SB3 2.9) only to name a diverged actor instead of torch's traceback.
    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        try:
            super().train(gradient_steps, batch_size)
        except ValueError:
            raise self._non_finite() from None

    def reset_expert(self) -> None:
        """Called at each episode start: clears the expert's delays and filters."""
        if self.expert is not None:
            self.expert.reset(self.expert_rng)

    # Overrides OffPolicyAlgorithm._sample_action (SB3 2.9): the one place that returns both the
    # action executed in the env and the (scaled) action stored in the replay buffer.
    def _sample_action(
        self, learning_starts: int, action_noise: Any = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        try:
            action, buffer_action = super()._sample_action(learning_starts, action_noise, n_envs)
        except ValueError:  # torch.distributions refuses a diverged actor's NaN parameters
            raise self._non_finite() from None
        if not np.isfinite(action).all():
            raise self._non_finite()
        self.last_step_expert = False
        if self.expert is None or self.num_timesteps >= self.schedule.window:
            self.policy_steps += n_envs
            return action, buffer_action
        env = self.env.envs[0].unwrapped  # type: ignore[union-attr]
        if not self.schedule.expert_acts(self.num_timesteps):
            self.expert.observe(env)  # the human watches the policy's steps too
            self.policy_steps += n_envs
            return action, buffer_action
        space = cast(spaces.Box, self.action_space)  # SAC accepts Box action spaces only
        expert_action = np.clip(
            np.asarray(self.expert.act(env), dtype=np.float64), space.low, space.high
        )
        executed = expert_action.astype(space.dtype)[None, :]
        self.expert_policy_gap += float(abs(executed[0, 0] - action[0, 0]))
        self.expert_steps += n_envs
        self.last_step_expert = True
        self.last_expert_command = getattr(self.expert, "last_command", None)
        if self.record_expert_actions:
            self.expert_log.append((self.num_timesteps, executed[0].copy()))
        return executed, self.policy.scale_action(executed)


class EpisodeRecorder(BaseCallback):
    """Records every finished training episode, resets the expert at episode starts and
    reports progress.

    Args:
        log: Where the episodes go.
        progress: Called every ``report_every`` steps with the budget used so far: episodes
            ended with an episode budget (``max_episodes``), env steps otherwise; or None.
        report_every: Steps between progress reports, >= 1.
        max_episodes: Stop training once this many episodes have ended (an episode
            budget), or None to train for the step budget.
        start: The env step training starts at (> 0 where a run resumes).

    Attributes:
        expert_at_start: The model's expert steps when the running episode began.
    """

    def __init__(
        self,
        log: EpisodeLog,
        progress: Callable[[int], None] | None = None,
        report_every: int = 200,
        max_episodes: int | None = None,
        start: int = 0,
    ) -> None:
        super().__init__()
        self.log = log
        self.max_episodes = max_episodes
        self.progress = progress
        self.report_every = report_every
        self._return = 0.0
        self._length = 0
        self._start = start
        self.expert_at_start = 0
        self._trajectory: list[list[float]] = []

    def _on_step(self) -> bool:
        model: FeedbackSAC = self.model  # type: ignore[assignment]
        info = self.locals["infos"][0]
        self._return += float(self.locals["rewards"][0])
        self._length += 1
        pose = info.get("pose")
        if pose is not None and (self._length - 1) % TRAJECTORY_STRIDE == 0:
            self._trajectory.append([round(float(pose[0]), 2), round(float(pose[1]), 2)])
        if self.locals["dones"][0]:
            if pose is not None:
                self._trajectory.append([round(float(pose[0]), 2), round(float(pose[1]), 2)])
            self.log.returns.append(self._return)
            self.log.lengths.append(self._length)
            self.log.start_steps.append(self._start)
            self.log.expert_steps.append(model.expert_steps - self.expert_at_start)
            self.log.successes.append(bool(info.get("lap_completed", False)))
            self.log.trajectories.append(self._trajectory)
            self._return, self._length, self._trajectory = 0.0, 0, []
            self._start = self.num_timesteps
            self.expert_at_start = model.expert_steps
            model.reset_expert()
        if self.progress is not None and self.num_timesteps % self.report_every == 0:
            used = self.num_timesteps if self.max_episodes is None else len(self.log.returns)
            self.progress(used)
        # Returning False ends SB3's learn() (BaseCallback.on_step contract).
        return self.max_episodes is None or len(self.log.returns) < self.max_episodes
