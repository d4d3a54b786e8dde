"""Per-step records of a training run (``hfbench run --record-transitions``) and their file.

A trainer fills one :class:`TransitionLog` per run: :meth:`TransitionLog.start_episode` with
the observation after each reset, then :meth:`TransitionLog.add` with one :class:`StepRecord`
per executed env step. Every step is kept as executed, the expert's included, with who acted
and, on the expert's steps, the expert's command before and after the feedback encoding.
The log is written beside the run file as ``DIR/transitions/<run file stem>.npz`` and read by
``hfbench export --minari``.

The last episode of a run is usually cut by the step budget: it then ends with neither
``terminated`` nor ``truncated`` set.
"""

from __future__ import annotations

import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from hfbench.records.untrusted_files import checked_file
from hfbench.scenarios.common.atomic_file import atomic_open
from hfbench.scenarios.common.errors import UserError

TRANSITIONS_FOLDER = "transitions"
TRANSITIONS_SUFFIX = ".npz"


@dataclass(frozen=True)
class StepRecord:
    """One executed env step of a training run.

    Attributes:
        action: The action executed in the env (the expert's on its steps), shape
            ``(action_dim,)``, env units.
        reward: The step's reward.
        next_observation: The observation after the step (the terminal one at an episode's
            end, not the next episode's reset), shape ``obs_shape``.
        terminated: The episode ended in a terminal state.
        truncated: The episode ended by its time limit.
        expert_acted: True when the expert's action was executed, False for the policy's (or
            SB3's warm-up random action).
        expert_raw: The expert's command before the encoding, shape ``(action_dim,)``
            (see ``hfbench.oracles.experts.expert.ExpertCommand``); None on the policy's steps.
        expert_encoded: The encoded command the env received, shape ``(action_dim,)``; None
            on the policy's steps.
    """

    action: np.ndarray
    reward: float
    next_observation: np.ndarray
    terminated: bool
    truncated: bool
    expert_acted: bool
    expert_raw: np.ndarray | None = None
    expert_encoded: np.ndarray | None = None


@dataclass
class TransitionLog:
    """All steps of one run, episode by episode.

    Args:
        observation_space: The env's observation space (a ``Box``).
        action_space: The env's action space (a ``Box``).
    """

    observation_space: gym.spaces.Box
    action_space: gym.spaces.Box
    observations: list[np.ndarray] = field(default_factory=list)
    steps: list[StepRecord] = field(default_factory=list)
    episode_lengths: list[int] = field(default_factory=list)

    def start_episode(self, observation: np.ndarray) -> None:
        """Begin an episode with the observation ``reset`` returned, shape ``obs_shape``."""
        self.observations.append(np.array(observation, copy=True))
        self.episode_lengths.append(0)

    def add(self, step: StepRecord) -> None:
        """Append one executed step to the current episode.

        Raises:
            RuntimeError: No episode was started.
        """
        if not self.episode_lengths:
            raise RuntimeError("start_episode must come before the first step")
        self.steps.append(step)
        self.observations.append(np.array(step.next_observation, copy=True))
        self.episode_lengths[-1] += 1

    def arrays(self) -> dict[str, np.ndarray]:
        """The log as flat arrays (``N`` steps, ``E`` episodes).

        Returns:
            ``observations`` ``(N + E, *obs_shape)`` (each episode's reset observation, then
            one per step), ``actions``, ``expert_raw``, ``expert_encoded`` ``(N, action_dim)``
            (NaN rows on the policy's steps), ``rewards`` ``(N,)``, ``terminations``,
            ``truncations``, ``expert_acted`` ``(N,)`` bool, ``episode_lengths`` ``(E,)``, and
            the spaces' bounds ``observation_low/high``, ``action_low/high``.
        """
        a = self.action_space.shape[0]
        nan = np.full(a, np.nan)
        obs_dtype = self.observation_space.dtype
        return {
            "observations": np.asarray(self.observations, dtype=obs_dtype).reshape(
                len(self.observations), *self.observation_space.shape
            ),
            "actions": np.asarray([s.action for s in self.steps], dtype=np.float32).reshape(-1, a),
            "rewards": np.asarray([s.reward for s in self.steps], dtype=np.float64),
            "terminations": np.asarray([s.terminated for s in self.steps], dtype=bool),
            "truncations": np.asarray([s.truncated for s in self.steps], dtype=bool),
            "expert_acted": np.asarray([s.expert_acted for s in self.steps], dtype=bool),
            "expert_raw": np.asarray(
                [nan if s.expert_raw is None else s.expert_raw for s in self.steps], dtype=float
            ).reshape(-1, a),
            "expert_encoded": np.asarray(
                [nan if s.expert_encoded is None else s.expert_encoded for s in self.steps],
                dtype=float,
            ).reshape(-1, a),
            "episode_lengths": np.asarray(self.episode_lengths, dtype=np.int64),
            "observation_low": self.observation_space.low,
            "observation_high": self.observation_space.high,
            "action_low": self.action_space.low,
            "action_high": self.action_space.high,
        }


def transitions_path(out: Path, run_file_name: str) -> Path:
    """Where the transitions of the run file ``run_file_name`` go in the sweep folder ``out``."""
    return out / TRANSITIONS_FOLDER / (Path(run_file_name).stem + TRANSITIONS_SUFFIX)


def write_transitions(path: Path, log: TransitionLog) -> None:
    """Write the log as a compressed ``.npz``, atomically (temp file, then rename)."""
    with atomic_open(path) as f:
        np.savez_compressed(f, allow_pickle=False, **log.arrays())  # numbers only


# The arrays of ``TransitionLog.arrays``: what a transitions file must hold.
REQUIRED_ARRAYS = frozenset(
    {
        *("observations", "actions", "rewards", "terminations", "truncations"),
        *("expert_acted", "expert_raw", "expert_encoded", "episode_lengths"),
        *("observation_low", "observation_high", "action_low", "action_high"),
    }
)


def read_transitions(path: Path, root: Path) -> dict[str, np.ndarray]:
    """The arrays of a transitions file (see :meth:`TransitionLog.arrays`).

    The file comes from a results folder: object arrays (pickles) are refused, and so is a
    file that links outside ``root`` or is no regular file.

    Args:
        path: The ``.npz`` file.
        root: The results folder it was found in.

    Raises:
        UserError: It links outside ``root``, is no regular file, is truncated, not an
            ``.npz``, holds object arrays or lacks an array of ``TransitionLog.arrays``.
    """
    try:
        with np.load(checked_file(path, root), allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as error:
        reason = " ".join(str(error).split())[:120] or type(error).__name__
        raise UserError(f"{path}: not a readable transitions file ({reason})") from None
    missing = sorted(REQUIRED_ARRAYS - set(arrays))
    if missing:
        raise UserError(f"{path}: not a transitions file (no {', '.join(missing)})")
    return arrays


def episodes(data: dict[str, np.ndarray]) -> list[dict[str, np.ndarray]]:
    """Split the flat arrays of a transitions file into episodes.

    Args:
        data: As returned by :func:`read_transitions`.

    Returns:
        Per episode with ``n`` steps: ``observations`` ``(n + 1, *obs_shape)``, ``actions``,
        ``expert_raw``, ``expert_encoded`` ``(n, action_dim)``, ``rewards``, ``terminations``,
        ``truncations``, ``expert_acted`` ``(n,)``.
    """
    out = []
    step, obs = 0, 0
    for n in data["episode_lengths"].tolist():
        piece = {
            key: data[key][step : step + n]
            for key in (
                "actions",
                "rewards",
                "terminations",
                "truncations",
                "expert_acted",
                "expert_raw",
                "expert_encoded",
            )
        }
        piece["observations"] = data["observations"][obs : obs + n + 1]
        out.append(piece)
        step += n
        obs += n + 1
    return out


class TransitionRecorder(BaseCallback):
    """Fills a :class:`TransitionLog` from SB3's rollout loop (one env).

    Reads what ``OffPolicyAlgorithm.collect_rollouts`` (SB3 2.9) has in its locals after each
    ``env.step`` (``actions`` as executed, ``new_obs``, ``rewards``, ``dones``, ``infos``) and
    the model's ``last_step_expert`` / ``last_expert_command`` (``FeedbackSAC``).

    Args:
        log: Where the steps go; its first episode starts at the first reset.
    """

    def __init__(self, log: TransitionLog) -> None:
        super().__init__()
        self.log = log

    def _on_training_start(self) -> None:
        self.log.start_episode(self.model._last_obs[0])  # type: ignore[index]

    def _on_step(self) -> bool:
        done = bool(self.locals["dones"][0])
        info = self.locals["infos"][0]
        new_obs = self.locals["new_obs"][0]
        # The VecEnv has already reset: the episode's last observation is in the info.
        next_obs = info["terminal_observation"] if done else new_obs
        truncated = done and bool(info.get("TimeLimit.truncated", False))
        command = getattr(self.model, "last_expert_command", None)
        expert = bool(getattr(self.model, "last_step_expert", False))
        self.log.add(
            StepRecord(
                action=np.array(self.locals["actions"][0], dtype=np.float32),
                reward=float(self.locals["rewards"][0]),
                next_observation=next_obs,
                terminated=done and not truncated,
                truncated=truncated,
                expert_acted=expert,
                expert_raw=command.raw if expert and command is not None else None,
                expert_encoded=command.encoded if expert and command is not None else None,
            )
        )
        if done:
            self.log.start_episode(new_obs)
        return True
