"""Watch trained agents: replay a run's saved policy on the run's own env, film it.

A run file holds the full config of its run, so the env is rebuilt exactly (scenario or
user network, observation mode, encoder) and the policy saved beside it
(``hfbench.records.policies``) drives it deterministically. The episodes are the run's own
evaluation episodes: the env is seeded with the run's evaluation seed once and each
episode continues its generator, as SB3's ``evaluate_policy`` does in ``run.evaluate``,
so the first ``eval_episodes`` returns equal the run file's ``eval_returns``.

Several runs (``compare``) are replayed side by side from the same spawns: every env is
seeded with the first run's evaluation seed (a reset draws the spawn, and SUMO's seed,
from the env's generator only, so equal seeds give equal spawns in every observation
mode). Each video frame is the runs' frames side by side; a run whose episode ended
keeps its last frame until all have ended.

``with_expert`` asks the expert at every step what it would steer and draws it beside the
policy's command; only the policy's action is executed. The expert is the run's own (its
channel, delays and encoding); for ``sac`` runs, which have none, the continuous steering
expert (driving) or the LQR (pendulum).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from hfbench.protocol.builders import make_env, make_expert, track_of
from hfbench.protocol.conditions import ORACLE_CONTINUOUS, STEER_CONTINUOUS, get_condition
from hfbench.protocol.config import RunConfig
from hfbench.protocol.seeds import eval_seed, expert_rng
from hfbench.records.policies import load_policy
from hfbench.records.run_files import RUNS_FOLDER, InvalidRunFile, read_run
from hfbench.records.run_record import RunRecord
from hfbench.scenarios.common.errors import UserError
from hfbench.scenarios.envs.unwrapped import box_action_space, driving_env
from hfbench.scenarios.render.video import VideoWriter

VIDEO_FPS = 10  # [frames/s] one frame per env step of dt = 0.1 s: real time
# The expert asked in runs without one (the baseline's): the continuous one of each track.
EXPERT_FOR_BASELINE = {"driving": STEER_CONTINUOUS.name, "pendulum": ORACLE_CONTINUOUS.name}
POLICY_COLOUR = (40, 110, 230)
EXPERT_COLOUR = (255, 140, 0)


@dataclass(frozen=True)
class WatchedRun:
    """A run file with its saved policy, ready to replay.

    Attributes:
        path: The run file.
        record: Its content.
        model: The saved policy (an SB3 ``SACPolicy``, rebuilt without unpickling).
    """

    path: Path
    record: RunRecord
    model: Any

    @property
    def config(self) -> RunConfig:
        """The run's config (as written in the run file)."""
        return self.record.config

    @property
    def label(self) -> str:
        """``condition seedN``, e.g. ``steer-discrete seed0``."""
        return f"{self.config.condition} seed{self.config.seed}"


@dataclass(frozen=True)
class EpisodeSummary:
    """One replayed episode of one run.

    Attributes:
        label: The run's ``condition seedN``.
        episode: Episode number, from 1.
        episode_return: Undiscounted return.
        length: Steps [steps of dt].
        ended: ``lap``, ``end of road``, ``off road``, ``collision``, ``pole fell`` or
            ``step limit``.
        laps: Laps completed (closed routes), passes to the end (open routes: 0 or 1);
            None for the pendulum.
        mean_abs_lateral: Mean absolute offset from the lane centre over the steps [m];
            None for the pendulum.
        mean_expert_gap: Mean |expert − policy| of the first action dimension (steer,
            in [-1, 1]; the pendulum's force in its own units) with ``with_expert``, else
            None.
        eval_return: The run file's evaluation return of this episode, where it has one.
    """

    label: str
    episode: int
    episode_return: float
    length: int
    ended: str
    laps: int | None
    mean_abs_lateral: float | None
    mean_expert_gap: float | None
    eval_return: float | None


def run_folder(path: Path) -> Path:
    """The sweep folder ``DIR`` of a run file ``DIR/runs/<stem>.json``."""
    return path.parent.parent if path.parent.name == RUNS_FOLDER else path.parent


def load_watched_run(path: Path) -> WatchedRun:
    """Read a run file and load its saved policy.

    Raises:
        UserError: Missing or invalid run file, a run saved without policy, or a policy
            that does not load or does not fit the run's env.
    """
    if not path.is_file():
        raise UserError(f"no such run file: {path}")
    try:
        record = RunRecord.from_dict(read_run(path))  # strict JSON, schema, known names
    except InvalidRunFile as error:
        raise UserError(f"{path}: not a valid hfbench run file ({error.reason})") from None
    except (ValueError, TypeError, KeyError):
        raise UserError(f"{path}: not a valid hfbench run file") from None
    if not record.policy_file:
        raise UserError(
            f"{path}: the run has no saved policy (run with --no-save-policy, or before "
            "policies were saved)"
        )
    policy = run_folder(path) / record.policy_file
    if not policy.is_file():
        raise UserError(
            f"policy file not found: {policy} (policies are git-ignored, not shipped: "
            f"retrain the run into a new folder with `{regenerate_command(record)}` and "
            "watch the run file it writes there)"
        )
    model = load_policy(policy, run_folder(path))
    return WatchedRun(path=path, record=record, model=model)


def regenerate_command(record: RunRecord) -> str:
    """The ``hfbench run`` that trains a run again (with its seeds below it) and saves its
    policy: the run's scenario, condition, budget and protocol flags, a new ``--out``."""
    c = record.config
    where = f"--net {c.net}" if c.net else f"--scenario {c.scenario}"
    budget = f"--episodes {c.episodes}" if c.episodes is not None else f"--steps {c.steps}"
    parts = [
        f"hfbench run {where} --obs {c.obs} --conditions {c.condition} --seeds {c.seed + 1}",
        f"{budget} --feedback-steps {c.feedback_steps} --period {c.period}",
        f"--expert-acts {c.expert_acts} --bins {c.bins} --eval-episodes {c.eval_episodes}",
        f"--trainer {c.trainer} --out retrained/{c.scenario.replace(':', '-')}",
    ]
    return " ".join(parts)


def _end_reason(kind: str, terminated: bool, info: dict[str, Any], closed: bool) -> str:
    if not terminated:
        return "step limit"
    if kind == "pendulum":
        return "pole fell"
    if info.get("lap_completed"):
        return "lap" if closed else "end of road"
    return "collision" if info.get("collision") else "off road"


class _Replay:
    """One run's env, expert and per-episode accumulators."""

    def __init__(self, run: WatchedRun, render: bool, with_expert: bool, seed: int) -> None:
        self.run = run
        self.kind = track_of(run.config)
        self.env = make_env(run.config, render_mode="rgb_array" if render else None)
        if run.model.observation_space != self.env.observation_space:
            self.env.close()
            raise UserError(
                f"{run.path}: the saved policy's observation space "
                f"{run.model.observation_space} does not fit the env's "
                f"{self.env.observation_space} (encoder or scenario changed since?)"
            )
        self.expert = None
        if with_expert:
            config = run.config
            if get_condition(config.condition).is_baseline:
                config = replace(config, condition=EXPERT_FOR_BASELINE[self.kind])
            self.expert = make_expert(config, self.env)
        self.expert_rng = expert_rng(run.config.seed)  # as the trainer's
        self.scale = float(np.max(np.abs(box_action_space(self.env).high[:1])))
        self.render = render
        self.seed_used = seed
        self.env.reset(seed=seed)  # the evaluation seed; episodes continue the generator
        self.done = True
        self.frame: np.ndarray | None = None

    def start(self) -> None:
        self.obs, _ = self.env.reset()
        if self.expert is not None:
            self.expert.reset(self.expert_rng)
        self.done = False
        self.ret, self.length = 0.0, 0
        self.lateral: list[float] = []  # |lateral offset| per step [m]
        self.gap: list[float] = []  # |expert - policy| steering per step
        self.steers: dict[str, float] = {"policy": 0.0}
        if self.expert is not None:
            self.steers["expert"] = 0.0
        self.info: dict[str, Any] = {}
        self.terminated = False
        self._draw()

    def step(self) -> None:
        action, _ = self.run.model.predict(self.obs, deterministic=True)
        self.steers["policy"] = float(action[0]) / self.scale
        if self.expert is not None:
            suggested = np.asarray(self.expert.act(self.env.unwrapped), dtype=np.float64)
            self.steers["expert"] = float(suggested[0]) / self.scale
            self.gap.append(abs(float(suggested[0]) - float(action[0])))
        self.obs, reward, terminated, truncated, self.info = self.env.step(action)
        self.ret += float(reward)
        self.length += 1
        if self.kind == "driving":
            self.lateral.append(abs(driving_env(self.env).privileged_state().lateral))
        self.terminated = bool(terminated)
        self.done = bool(terminated or truncated)
        self._draw()

    def _draw(self) -> None:
        if not self.render:
            return
        from hfbench.scenarios.render.chase_view import draw_steering, put_text

        frame = np.ascontiguousarray(self.env.render())
        colours = {"policy": POLICY_COLOUR, "expert": EXPERT_COLOUR}
        if self.expert is not None:
            draw_steering(frame, self.steers, colours)
        status = f"  ended: {self.reason()}" if self.done else ""
        put_text(frame, f"{self.run.label}  return {self.ret:.1f}{status}", (8, 40))
        self.frame = frame

    def drawn(self) -> np.ndarray:
        """The frame drawn last (the replay renders)."""
        if self.frame is None:
            raise RuntimeError("the replay draws no frames (render is off)")
        return self.frame

    def reason(self) -> str:
        closed = self.kind == "driving" and driving_env(self.env).road.closed
        return _end_reason(self.kind, self.terminated, self.info, closed)

    def summary(self, episode: int) -> EpisodeSummary:
        evals = self.run.record.eval_returns
        own_spawns = eval_seed(self.run.config.seed) == self.seed_used
        laps = None
        if self.kind == "driving":
            closed = driving_env(self.env).road.closed
            laps = int(self.info.get("laps", 0)) if closed else int(self.reason() == "end of road")
        return EpisodeSummary(
            label=self.run.label,
            episode=episode,
            episode_return=self.ret,
            length=self.length,
            ended=self.reason(),
            laps=laps,
            mean_abs_lateral=float(np.mean(self.lateral)) if self.lateral else None,
            mean_expert_gap=float(np.mean(self.gap)) if self.gap else None,
            eval_return=float(evals[episode - 1]) if own_spawns and episode <= len(evals) else None,
        )

    def close(self) -> None:
        self.env.close()


def _tile(frames: list[np.ndarray]) -> np.ndarray:
    """Frames side by side (one row up to 3, else rows of 2), padded to equal heights."""
    import cv2

    height = max(f.shape[0] for f in frames)
    frames = [
        f if f.shape[0] == height else cv2.resize(f, (f.shape[1] * height // f.shape[0], height))
        for f in frames
    ]
    if len(frames) <= 3:
        return np.hstack(frames)
    if len(frames) % 2:
        frames.append(np.zeros_like(frames[-1]))
    return np.vstack([np.hstack(frames[k : k + 2]) for k in range(0, len(frames), 2)])


def watch(
    runs: list[WatchedRun],
    episodes: int = 1,
    video: Path | None = None,
    with_expert: bool = False,
    on_episode: Callable[[EpisodeSummary], None] | None = None,
) -> list[EpisodeSummary]:
    """Replay saved policies deterministically, optionally filming them side by side.

    Args:
        runs: One run, or several (``compare``) of one scenario; the first sets the spawns.
        episodes: Episodes per run, ≥ 1.
        video: mp4 to write (H.264, 10 frames/s, one frame per step), or None.
        with_expert: Ask each run's expert for its steering at every step (reported as
            ``mean_expert_gap``, drawn in the video).
        on_episode: Called with each episode's summary as it ends.

    Returns:
        The summaries, run by run within each episode.

    Raises:
        UserError: No runs, runs of different scenarios, or a video that cannot be written.
    """
    if not runs:
        raise UserError("nothing to watch: give a run file")
    if episodes < 1:
        raise UserError(f"--episodes must be a positive integer, got {episodes}")
    scenarios = {(r.config.scenario, r.config.net, r.config.route) for r in runs}
    if len(scenarios) > 1:
        names = ", ".join(sorted({r.config.scenario for r in runs}))
        raise UserError(f"--compare needs runs of one scenario, got: {names}")
    if video is not None and video.is_dir():  # os.replace onto it would fail at the end
        raise UserError(f"--video {video} is a folder: give a file, e.g. {video / 'watch.mp4'}")
    seed = eval_seed(runs[0].config.seed)
    writer = VideoWriter(video, VIDEO_FPS) if video is not None else None
    replays: list[_Replay] = []
    summaries: list[EpisodeSummary] = []
    try:
        for run in runs:
            replays.append(_Replay(run, writer is not None, with_expert, seed))
        for episode in range(1, episodes + 1):
            for replay in replays:
                replay.start()
            while True:
                if writer is not None:
                    writer.write(_tile([r.drawn() for r in replays]))
                if all(r.done for r in replays):
                    break
                for replay in replays:
                    if not replay.done:
                        replay.step()
            for replay in replays:
                summary = replay.summary(episode)
                summaries.append(summary)
                if on_episode is not None:
                    on_episode(summary)
    except BaseException:
        if writer is not None:
            writer.abort()
        raise
    finally:
        for replay in replays:
            replay.close()
    if writer is not None:
        try:
            writer.finish()
        except OSError as error:  # the target cannot take the video: no .partial is left
            writer.abort()
            raise UserError(f"cannot write video {video}: {error.strerror or error}") from None
    return summaries


def format_summary(summary: EpisodeSummary) -> str:
    """One line: ``sac seed0 episode 1: return 123.4, 350 steps, ...``."""
    parts = [f"return {summary.episode_return:.1f}"]
    if summary.eval_return is not None:
        parts[0] += f" (run's evaluation: {summary.eval_return:.1f})"
    parts.append(f"{summary.length} steps")
    if summary.laps is not None:
        parts.append(f"laps {summary.laps}")
    if summary.mean_abs_lateral is not None:
        parts.append(f"mean |lateral| {summary.mean_abs_lateral:.2f} m")
    if summary.mean_expert_gap is not None:
        parts.append(f"mean |expert - policy| {summary.mean_expert_gap:.3f}")
    parts.append(f"ended: {summary.ended}")
    return f"{summary.label} episode {summary.episode}: " + ", ".join(parts)
