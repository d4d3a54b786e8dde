"""A real-time session: a person gives feedback through a device while SAC trains.

``HumanSession.attach(env)`` returns the env wrapped in ``RealtimeEnv`` and a
``HumanExpert`` for the trainer. Per env step, whichever comes first (the expert asked for
its action, or the env stepped) begins the step: window events are handled (pause, quit),
the session waits for the step's tick (``dt / realtime_factor`` after the last), then the
device is read on the true state. Only the feedback window is paced: once the person's
part is over (``window_steps``), the run goes on at full speed, the window redrawn every
``FREE_REDRAW_EVERY`` steps (a person would otherwise watch the agent drive alone for the
rest of the budget, e.g. 21-94 minutes at the paper's 12.8 k-56 k steps). The expert turns
the signal into the channel's command and encodes it with the condition's encoding
(``hfbench.oracles.human_model.encodings.encode``, the same function as the simulated
human's); the env's step ends the step: the row is recorded
and the window redrawn.

Keys: ``P`` or space pause and resume (or the profile's joystick button); ``Esc`` or
closing the window stops the session (``KeyboardInterrupt``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from hfbench.human.display import SessionDisplay
from hfbench.human.recording import write_session
from hfbench.human.sources import PAUSE, Source
from hfbench.oracles.controllers.lateral_lqr import LateralLQR
from hfbench.oracles.controllers.pure_pursuit import PurePursuit
from hfbench.oracles.controllers.speed_keeper import SpeedKeeper
from hfbench.oracles.experts.driving_expert import gaze_yaw
from hfbench.oracles.human_model.encodings import encode
from hfbench.oracles.human_model.quantizer import Quantizer
from hfbench.scenarios.common.errors import UserError
from hfbench.scenarios.envs.unwrapped import driving_env

PAUSE_POLL = 0.03  # [s] event polling while paused or waiting for a tick
MAX_WAIT_SLICE = 0.01  # [s] the wait for a tick is cut into slices so keys stay responsive
FREE_REDRAW_EVERY = 50  # [steps] after the window: redraw (and read keys) this often


def command_of(signal: float, channel: str, head_gain: float) -> float:
    """The channel's steering command [-1, 1] for a device signal.

    Args:
        signal: Steering command (steer channel) or head yaw [rad] (head channel).
        channel: ``"steer"`` or ``"head"``.
        head_gain: Steering command per radian of head yaw [1/rad], as the simulated
            head's ``HeadChannelConfig.gain``.
    """
    value = signal if channel == "steer" else head_gain * signal
    return min(max(float(value), -1.0), 1.0)


def earlier_packets(summary: Any) -> dict[str, int]:
    """The packet counts of an interrupted recording's summary, flat: ``packets`` and each
    kind of ``bad_packet_kinds`` (``size``, ``non_finite``); a count that is not a
    non-negative integer is left out (the recording is a file of the results folder)."""
    if not isinstance(summary, dict):
        return {}
    kinds = summary.get("bad_packet_kinds")
    pairs = [("packets", summary.get("packets"))]
    pairs += list(kinds.items()) if isinstance(kinds, dict) else []
    return {
        str(key): value
        for key, value in pairs
        if isinstance(value, int) and not isinstance(value, bool) and value >= 0
    }


class HumanExpert:
    """The trainer's expert (``hfbench.oracles.experts.expert.Expert``) backed by a session."""

    def __init__(self, session: HumanSession) -> None:
        self.session = session
        self.speed = SpeedKeeper()
        self._rng = np.random.default_rng(0)

    def reset(self, rng: np.random.Generator) -> None:
        """An episode starts; ``rng`` draws the head-continuous encoding's noise."""
        self._rng = rng

    def observe(self, env: gym.Env) -> None:
        """A policy step of the window: the device is read and recorded all the same."""
        self.session.begin_step(env)

    def act(self, env: gym.Env) -> np.ndarray:
        """``[encoded steering, throttle]`` (float32): the person's command, encoded."""
        session = self.session
        session.begin_step(env)
        command = session.pending["command"]
        encoded = encode(command, session.encoding, session.channel, session.quantizer, self._rng)
        session.mark_executed(encoded)
        throttle = self.speed.throttle(driving_env(env).privileged_state())
        return np.array([encoded, throttle], dtype=np.float32)


class RealtimeEnv(gym.Wrapper):
    """Paces the env at real time and records every step into the session."""

    def __init__(self, env: gym.Env, session: HumanSession) -> None:
        super().__init__(env)
        self.session = session

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self.session.episode_started(self.env.unwrapped)
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        self.session.begin_step(self.env.unwrapped)
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.session.end_step(self.env.unwrapped, action, float(reward))
        return obs, float(reward), terminated, truncated, info


class HumanSession:
    """One session: device, pacing, window, recording.

    Args:
        source: The device.
        channel: The condition's channel, ``"steer"`` or ``"head"`` (the device's).
        encoding: ``"continuous"`` or ``"discrete"``.
        bins: Bins of the discrete encoding (the head's reading too), >= 1.
        head_gain: Steering command per radian of head yaw [1/rad].
        window_steps: The feedback window [env steps], >= 0 (``attach`` takes the schedule
            within it).
        realtime_factor: Speed-up over real time, > 0 (``math.inf``: no pacing).
        steer_oracle: Oracle whose command on the same state is recorded (calibration).
        gaze: Gives the look-ahead point whose yaw is recorded (calibration).
        seed: Seeds the device's own noise (the simulated human's).
        meta: Recorded as is in the session file (scenario, condition, config, ...).
        show: Open the window (False: draw nothing; the recording is the same).
        camera: Draw the car's camera frame in the window.
    """

    def __init__(
        self,
        source: Source,
        channel: str,
        encoding: str,
        bins: int,
        head_gain: float,
        window_steps: int,
        realtime_factor: float = 1.0,
        steer_oracle: LateralLQR | PurePursuit | None = None,
        gaze: PurePursuit | None = None,
        seed: int = 0,
        meta: dict[str, Any] | None = None,
        show: bool = True,
        camera: bool = True,
    ) -> None:
        if not realtime_factor > 0.0:
            raise UserError(f"--realtime-factor must be > 0, got {realtime_factor}")
        if source.channel != channel:
            raise UserError(f"the {source.name} gives {source.channel} feedback, not {channel}")
        self.source = source
        self.channel = channel
        self.encoding = encoding
        self.quantizer = Quantizer(-1.0, 1.0, bins)
        self.head_gain = float(head_gain)
        self.window_steps = int(window_steps)
        self.expert_acts: Callable[[int], bool] = lambda step: True
        """Whether the expert acts at a step of the run (set by ``attach``)."""
        self.realtime_factor = float(realtime_factor)
        self.steer_oracle = steer_oracle or LateralLQR()
        self.gaze = gaze or PurePursuit()
        self.meta = dict(meta or {})
        self.show = show
        self.camera = camera
        self.rows: list[dict[str, Any]] = []
        """The recording so far, one dict per step."""
        self.pending: dict[str, Any] = {}
        """The row of the step begun and not yet ended."""
        self.paused_seconds = 0.0
        self._earlier_packets: dict[str, int] = {}  # a resumed recording's packet counts
        self._rng = np.random.default_rng([seed, 14])
        self._display: SessionDisplay | None = None
        self._begun = False
        self._paused = False
        self._step = 0
        self._episode = -1
        self._episode_step = 0
        self._return = 0.0
        self._start = 0.0
        self._tick: float | None = None  # the first step's tick is when it begins
        self._read_at = 0.0
        self._last_end: float | None = None
        self._wall_offset = 0.0  # [s] wall time of a resumed recording's last row
        self._dt = 0.1
        self._view: tuple[float, float, float, np.ndarray] = (0.0, 0.0, 0.0, np.zeros((0, 4)))

    # ------------------------------------------------------------------ wiring

    def attach(
        self, env: gym.Env, expert_acts: Callable[[int], bool] | None = None
    ) -> tuple[RealtimeEnv, HumanExpert]:
        """The env wrapped for real time and the expert to give the trainer.

        Args:
            env: The training env (a driving env, possibly wrapped).
            expert_acts: The trainer's schedule: whether the expert acts at a step of the
                run; None = every step of the window.

        Raises:
            UserError: No display for the window.
        """
        if expert_acts is not None:
            self.expert_acts = expert_acts
        unwrapped = driving_env(env)
        self._dt = float(unwrapped.privileged_state().dt)
        if self.show:
            try:
                self._display = SessionDisplay(unwrapped.road, camera=self.camera)
            except RuntimeError as error:
                raise UserError(
                    f"cannot open the session window ({error}); "
                    "SDL_VIDEODRIVER=dummy runs a session without one"
                ) from None
        self._start = time.perf_counter() - self._wall_offset
        return RealtimeEnv(env, self), HumanExpert(self)

    @property
    def step_period(self) -> float:
        """Wall time of one env step of the feedback window [s] (0 without pacing; steps
        after the window are never paced)."""
        return 0.0 if math.isinf(self.realtime_factor) else self._dt / self.realtime_factor

    def paced(self, step: int) -> bool:
        """Whether step ``step`` of the run waits for its tick: within the window only."""
        return step < self.window_steps

    def turn(self, step: int) -> str:
        """Whose action step ``step`` executes: ``"expert"``, ``"policy"``, or ``"free"``
        after the window."""
        if step >= self.window_steps:
            return "free"
        return "expert" if self.expert_acts(step) else "policy"

    def resume(self, rows: list[dict[str, Any]], meta: dict[str, Any], steps: int) -> None:
        """Go on from an interrupted session's recording: its first ``steps`` rows (the
        steps its checkpoint holds) are kept, the clock and episodes continue after them,
        and the metadata notes where each resumption began (``resumed_at_steps``).

        Raises:
            UserError: The recording holds fewer than ``steps`` rows.
        """
        if len(rows) < steps:
            raise UserError(f"the interrupted recording has {len(rows)} steps, not {steps}")
        self.rows = list(rows[:steps])
        self._step = steps
        self._episode = max((int(r["episode"]) for r in self.rows), default=-1)
        self.paused_seconds = float((meta.get("summary") or {}).get("paused_s", 0.0))
        self._wall_offset = float(self.rows[-1]["wall_time"]) if self.rows else 0.0
        self.meta["resumed_at_steps"] = [*meta.get("resumed_at_steps", []), steps]
        self._earlier_packets = earlier_packets(meta.get("summary"))

    # ------------------------------------------------------------------ events and time

    def _pump(self) -> None:
        if self._display is None:
            return
        pg = self._display.pg
        for event in pg.event.get():
            if event.type == pg.QUIT or (event.type == pg.KEYDOWN and event.key == pg.K_ESCAPE):
                raise KeyboardInterrupt
            toggle = event.type == pg.KEYDOWN and event.key in (pg.K_p, pg.K_SPACE)
            if self.source.handle(event) == PAUSE or toggle:
                self._paused = not self._paused

    def _wait_for_tick(self) -> float:
        """Wait for this step's tick; returns the slack [s] found (negative: late), NaN
        after the window (full speed: no tick, keys read every ``FREE_REDRAW_EVERY`` steps)."""
        if not self.paced(self._step) and not self._paused:
            if self._step % FREE_REDRAW_EVERY == 0:
                self._pump()
            if not self._paused:
                return math.nan
        self._pump()
        if self._tick is None:
            self._tick = time.perf_counter()
        if self._paused:
            paused_at = time.perf_counter()
            while self._paused:
                self._redraw(paused=True)
                time.sleep(PAUSE_POLL)
                self._pump()
            pause = time.perf_counter() - paused_at
            self.paused_seconds += pause
            self._tick += pause
        now = time.perf_counter()
        slack = self._tick - now
        while now < self._tick:
            time.sleep(min(MAX_WAIT_SLICE, self._tick - now))
            self._pump()
            now = time.perf_counter()
        # A late step moves the clock on instead of rushing the next ones to catch up.
        self._tick = max(self._tick, now) + self.step_period
        return slack

    # ------------------------------------------------------------------ steps

    def episode_started(self, env: gym.Env) -> None:
        """The env was reset."""
        self._episode += 1
        self._episode_step = 0
        self._return = 0.0
        self.source.reset(self._rng)
        self._begun = False
        self._look(env)
        self._redraw()

    def begin_step(self, env: gym.Env) -> None:
        """Wait for the tick and read the device (once per step; later calls do nothing)."""
        if self._begun:
            return
        began = time.perf_counter()
        compute = 0.0 if self._last_end is None else began - self._last_end
        slack = self._wait_for_tick()
        state = driving_env(env).privileged_state()
        self._read_at = time.perf_counter()
        reading = self.source.read(state)
        self.pending = {
            "step": self._step,
            "episode": self._episode,
            "episode_step": self._episode_step,
            "turn": self.turn(self._step),
            "raw": [float(v) for v in reading.raw],
            "executed": False,
            "wall_time": time.perf_counter() - self._start,
            "signal": float(reading.signal),
            "command": command_of(reading.signal, self.channel, self.head_gain),
            "encoded": math.nan,
            "x": state.x,
            "y": state.y,
            "heading": state.heading,
            "speed": state.speed,
            "s": state.s,
            "lateral": state.lateral,
            "heading_error": state.heading_error,
            "curvature": state.curvature,
            "oracle_steer": float(self.steer_oracle.steer(state)),
            "gaze_yaw": gaze_yaw(state, self.gaze.lookahead_point(state)),
            "compute": compute,
            "slack": slack,
            "frame": math.nan,
        }
        self._begun = True

    def mark_executed(self, encoded: float) -> None:
        """The expert's encoded command is this step's action."""
        self.pending["encoded"] = float(encoded)
        self.pending["executed"] = True

    def end_step(self, env: gym.Env, action: Any, reward: float) -> None:
        """Record the step's row and redraw."""
        row = self.pending
        row["steer"] = float(action[0])
        row["throttle"] = float(action[1])
        row["reward"] = float(reward)
        self.rows.append(row)
        self._return += reward
        self._step += 1
        self._episode_step += 1
        self._begun = False
        self._look(env)
        if self.paced(self._step) or self._step % FREE_REDRAW_EVERY == 0:
            self._redraw()
        self._last_end = time.perf_counter()
        row["frame"] = self._last_end - self._read_at

    def _redraw(self, paused: bool = False) -> None:
        if self._display is None:
            return
        last = self.rows[-1] if self.rows else None
        upcoming = self.turn(self._step)
        left = max(self.window_steps - self._step, 0)
        lines = [
            "PAUSED (P to resume)" if paused else f"next: {upcoming}",
            *([] if self.paced(self._step) else ["window over: full speed"]),
            f"episode {max(self._episode, 0)}  step {self._episode_step}",
            f"window: {left} steps left",
            f"return {self._return:.1f}",
            f"device: {self.source.name}",
        ]
        if last is not None:
            unit = "rad" if self.channel == "head" else ""
            lines.append(f"signal {last['signal']:+.3f} {unit}".rstrip())
            lines.append(f"spare {1000 * last['slack']:+.0f} ms")
        self._display.draw(*self._view, lines)

    def _look(self, env: gym.Env) -> None:
        state = driving_env(env).privileged_state()
        self._view = (state.x, state.y, state.heading, state.vehicles)

    # ------------------------------------------------------------------ results

    def summary(self) -> dict[str, Any]:
        """What the run record keeps of the session: device, counts and timing margins.

        ``work_*`` is the wall time a step takes without waiting [s]: the time between two
        steps (policy, gradient step: ``compute``) and the step itself (device, env,
        drawing: ``frame``); ``margin_*`` is one minus its share of the step period (1:
        idle, below 0: slower than real time), at the median and the 95th percentile step.
        Timing counts the paced steps only (the window's, ``paced_steps``): the rest run
        at full speed. A network device (opentrack) adds ``packets`` (datagrams used),
        ``bad_packets`` (datagrams dropped) and ``bad_packet_kinds`` (dropped, by why:
        ``size``, ``non_finite``), over the whole session, resumptions included.
        """
        paced = [r for r in self.rows[1:] if self.paced(r["step"])]  # the window's steps
        compute = np.array([r["compute"] + r["frame"] for r in paced], dtype=np.float64)
        compute = compute[np.isfinite(compute)]  # a step cut short has no frame time
        period = self.step_period
        out: dict[str, Any] = {
            "device_name": self.source.name,
            "channel": self.channel,
            "steps": len(self.rows),
            "device_steps_executed": sum(bool(r["executed"]) for r in self.rows),
            "realtime_factor": None if math.isinf(self.realtime_factor) else self.realtime_factor,
            "step_period_s": period,
            "paused_s": self.paused_seconds,
            "late_steps": sum(r["slack"] < 0.0 for r in paced),
            "paced_steps": min(len(self.rows), self.window_steps),
        }
        if compute.size:
            median, p95 = float(np.median(compute)), float(np.percentile(compute, 95))
            out["work_median_s"] = median
            out["work_p95_s"] = p95
            if period > 0:
                out["margin_median"] = 1.0 - median / period
                out["margin_p95"] = 1.0 - p95 / period
        packets = getattr(self.source, "packets", None)
        if packets is not None:
            out["packets"] = self._earlier_packets.get("packets", 0) + packets
        bad = getattr(self.source, "bad_packet_kinds", None)
        if bad is not None:  # a network device: what it dropped, and why
            kinds = {kind: self._earlier_packets.get(kind, 0) + n for kind, n in bad.items()}
            out["bad_packets"] = sum(kinds.values())
            out["bad_packet_kinds"] = kinds
        return out

    def write(self, path: Path) -> None:
        """Write the recording (atomically) with the session's metadata."""
        profile = getattr(self.source, "profile", None)
        meta = {
            **self.meta,
            "device_name": self.source.name,
            "raw_names": list(self.source.raw_names),
            "profile": asdict(profile) if profile is not None else None,
            "channel": self.channel,
            "encoding": self.encoding,
            "bins": self.quantizer.bins,
            "head_gain": self.head_gain,
            "dt": self._dt,
            "window_steps": self.window_steps,
            "realtime_factor": None if math.isinf(self.realtime_factor) else self.realtime_factor,
            "summary": self.summary(),
        }
        write_session(path, self.rows, meta)

    def close(self) -> None:
        """Close window and device."""
        if self._display is not None:
            self._display.close()
            self._display = None
        self.source.close()
