"""Human feedback sources, sessions, recordings and calibration, without a person:
pygame's dummy video driver with posted events, an opentrack UDP sender on 127.0.0.1, and
sessions recorded from the simulated human with known constants.

What needs a physical device and is not tested here: that SDL opens a real gamepad or
wheel (``JoystickSource(open_device=True)``) and that its axis numbering matches the
shipped profiles; the axis mapping behind it is tested with posted ``JOYAXISMOTION``
events.
"""

from __future__ import annotations

import math
import socket
import threading
import time

import numpy as np
import pygame
import pytest

from hfbench.cli.entry import main
from hfbench.human.axes import AxisProfile, load_profile
from hfbench.human.calibrate import (
    _lag,
    fit_head,
    fit_steer,
    load_channel_profile,
)
from hfbench.human.recording import read_session
from hfbench.human.session import HumanSession
from hfbench.human.sources import (
    OPENTRACK_PACKET,
    JoystickSource,
    KeyboardSource,
    OpenTrackSource,
    SimulatedSource,
    parse_device,
)
from hfbench.oracles.controllers.lateral_lqr import LateralLQR
from hfbench.oracles.controllers.pure_pursuit import PurePursuit
from hfbench.oracles.human_model.channels import SteerChannelConfig
from hfbench.scenarios.common.errors import UserError
from hfbench.scenarios.envs.driving_env import DrivingConfig, DrivingEnv


@pytest.fixture(autouse=True)
def no_display(monkeypatch):
    """Every window of these tests opens on SDL's dummy video driver."""
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")


def drive(source, channel: str, encoding: str, steps: int, show: bool, events=None,
          window: int | None = None, realtime_factor: float = math.inf):  # fmt: skip
    """The expert (backed by a session on ``source``) drives every step of curvy_loop;
    ``events(step)`` may post pygame events before a step; ``window`` is the feedback
    window (default: every step). Returns the session."""
    env = DrivingEnv("curvy_loop", DrivingConfig(obs="truth"))
    env.reset(seed=0)
    session = HumanSession(
        source,
        channel,
        encoding,
        bins=50,
        head_gain=1.5,
        window_steps=steps if window is None else window,
        realtime_factor=realtime_factor,
        show=show,
        camera=False,
        meta={"config": {"scenario": "curvy_loop"}},
    )
    wrapped, expert = session.attach(env)
    rng = np.random.default_rng(0)
    wrapped.reset(seed=0)
    expert.reset(rng)
    try:
        for step in range(steps):
            if events is not None:
                events(step)
            _, _, terminated, truncated, _ = wrapped.step(expert.act(env))
            if terminated or truncated:
                wrapped.reset()
                expert.reset(rng)
    finally:
        session.close()
        env.close()
    return session


def post(kind: int, **attributes) -> None:
    pygame.event.post(pygame.event.Event(kind, **attributes))


# ---------------------------------------------------------------------- devices


def test_parse_device():
    assert parse_device("opentrack").port == 4242
    assert parse_device("opentrack:5555").port == 5555
    spec = parse_device("opentrack:0.0.0.0:5555")
    assert (spec.host, spec.port) == ("0.0.0.0", 5555)
    assert str(parse_device("wheel")) == "wheel"
    for bad in ("joystick", "opentrack:x", "opentrack:70000", "keyboard:1"):
        with pytest.raises(UserError):
            parse_device(bad)


def test_axis_profile_deadzone_sign_scale():
    p = AxisProfile(axis=0, invert=True, deadzone=0.1, scale=2.0)
    assert p.apply(0.05) == 0.0
    assert p.apply(-0.6) == pytest.approx(1.0)  # (0.6 - 0.1) * 2, flipped
    assert p.apply(0.35) == pytest.approx(-0.5)
    assert math.isnan(p.apply(math.nan))


def test_shipped_profiles_load_and_bad_ones_are_user_errors(tmp_path):
    assert load_profile("gamepad").invert is True
    assert load_profile("logitech_wheel").scale == 4.0
    assert load_profile("opentrack").axis == 3
    bad = tmp_path / "bad.toml"
    bad.write_text("axis = 0\nsensitivity = 2\n")
    with pytest.raises(UserError, match="unknown keys sensitivity"):
        load_profile(bad)
    bad.write_text('axis = "zero"\n')
    with pytest.raises(UserError, match="axis must be a int"):
        load_profile(bad)
    with pytest.raises(UserError):
        load_profile("no-such-profile")


def test_keyboard_posted_events_steer_and_spring_back():
    def events(step: int) -> None:
        if step == 0:
            post(pygame.KEYDOWN, key=pygame.K_LEFT)
        if step == 2:
            post(pygame.KEYUP, key=pygame.K_LEFT)
        if step == 4:
            post(pygame.KEYDOWN, key=pygame.K_RIGHT)

    session = drive(KeyboardSource(), "steer", "continuous", 6, show=True, events=events)
    wheel = [r["signal"] for r in session.rows]
    rate, back = 2.5 * 0.1, 4.0 * 0.1  # keyboard.toml: per 0.1 s step
    assert wheel == pytest.approx([rate, 2 * rate, 2 * rate - back, 0.0, -rate, -2 * rate])
    assert [r["raw"][:2] for r in session.rows[:2]] == [[1.0, 0.0], [1.0, 0.0]]
    # Continuous steer feedback is the signal as is, and it is what was executed.
    assert [r["steer"] for r in session.rows] == pytest.approx(wheel, abs=1e-6)
    assert all(r["executed"] for r in session.rows)


def test_gamepad_axis_mapping_from_posted_joyaxismotion():
    source = JoystickSource(load_profile("gamepad"), open_device=False)
    values = [-0.5, 0.05, 0.9, 0.9]

    def events(step: int) -> None:
        post(pygame.JOYAXISMOTION, joy=0, instance_id=0, axis=0, value=values[step])
        post(pygame.JOYAXISMOTION, joy=0, instance_id=0, axis=1, value=0.7)  # not steering

    session = drive(source, "steer", "discrete", 4, show=True, events=events)
    signal = [r["signal"] for r in session.rows]
    # gamepad.toml: inverted, deadzone 0.08: -0.5 -> +0.42, 0.05 -> 0, 0.9 -> -0.82.
    assert signal == pytest.approx([0.42, 0.0, -0.82, -0.82])
    # Discrete feedback: the bin centre of 50 bins over [-1, 1].
    assert [r["encoded"] for r in session.rows] == pytest.approx([0.42, 0.02, -0.82, -0.82])
    assert session.rows[0]["raw"][:2] == [-0.5, 0.7]


def test_wheel_profile_scales_the_wheel_angle():
    source = JoystickSource(load_profile("logitech_wheel"), open_device=False)
    session = drive(
        source,
        "steer",
        "continuous",
        1,
        show=True,
        events=lambda step: post(pygame.JOYAXISMOTION, joy=0, instance_id=0, axis=0, value=-0.1),
    )
    assert session.rows[0]["signal"] == pytest.approx((0.1 - 0.01) * 4.0)


def test_pause_key_stops_the_clock_until_pressed_again():
    def events(step: int) -> None:
        if step == 1:
            post(pygame.KEYDOWN, key=pygame.K_p)
            threading.Timer(0.3, post, (pygame.KEYDOWN,), {"key": pygame.K_p}).start()

    session = drive(KeyboardSource(), "steer", "continuous", 3, show=True, events=events)
    assert 0.25 < session.paused_seconds < 5.0
    assert len(session.rows) == 3


def test_only_the_feedback_window_is_paced_in_real_time():
    """10 window steps at 2x real time take 0.5 s; the 50 steps after it run at full speed
    (the window still drawn now and then), untimed."""
    source = SimulatedSource("steer", LateralLQR(), PurePursuit())
    session = drive(source, "steer", "continuous", 60, show=True, window=10, realtime_factor=2.0)
    wall = [r["wall_time"] for r in session.rows]
    assert wall[9] - wall[0] >= 9 * 0.05 - 0.01  # paced: one tick of 0.05 s per step
    assert wall[59] - wall[10] < 0.5 * (49 * 0.05)  # not paced: far faster than the ticks
    assert all(math.isnan(r["slack"]) for r in session.rows[10:])
    summary = session.summary()
    assert summary["paced_steps"] == 10 and summary["late_steps"] <= 9


def test_a_gamepad_button_pauses_too():
    source = JoystickSource(load_profile("gamepad"), open_device=False)

    def events(step: int) -> None:
        if step == 0:
            post(pygame.JOYBUTTONDOWN, joy=0, instance_id=0, button=7)
            threading.Timer(
                0.2, post, (pygame.JOYBUTTONDOWN,), {"joy": 0, "instance_id": 0, "button": 7}
            ).start()

    session = drive(source, "steer", "continuous", 2, show=True, events=events)
    assert session.paused_seconds > 0.15


def send_opentrack(port: int, yaw_deg: float, count: int = 1) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender:
        for _ in range(count):
            sender.sendto(
                OPENTRACK_PACKET.pack(1.0, 2.0, 3.0, yaw_deg, 4.0, 5.0), ("127.0.0.1", port)
            )


def test_opentrack_source_reads_the_latest_yaw_in_radians():
    source = OpenTrackSource(load_profile("opentrack"), "127.0.0.1", 0)
    try:
        state = DrivingEnv("curvy_loop", DrivingConfig(obs="truth")).privileged_state()
        assert math.isnan(source.read(state).raw[3]) and source.read(state).signal == 0.0
        send_opentrack(source.port, 10.0)
        send_opentrack(source.port, -20.0)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender:
            sender.sendto(b"short", ("127.0.0.1", source.port))
        time.sleep(0.05)
        reading = source.read(state)
        assert reading.raw == (1.0, 2.0, 3.0, -20.0, 4.0, 5.0)
        assert reading.signal == pytest.approx(math.radians(-20.0 + 0.5))  # deadzone 0.5°
        assert (source.packets, source.bad_packets) == (2, 1)
    finally:
        source.close()


def test_opentrack_port_in_use_is_a_user_error():
    first = OpenTrackSource(load_profile("opentrack"), "127.0.0.1", 0)
    try:
        with pytest.raises(UserError, match="cannot listen for opentrack"):
            OpenTrackSource(load_profile("opentrack"), "127.0.0.1", first.port)
    finally:
        first.close()


# ---------------------------------------------------------------------- calibration


def test_fit_steer_recovers_delay_gain_bias_noise_on_synthetic_data():
    rng = np.random.default_rng(1)
    oracle = 0.5 * np.sin(np.arange(600) * 0.07) + 0.1 * rng.standard_normal(600)
    signal = np.full(600, np.nan)
    signal[4:] = 0.8 * oracle[:-4] + 0.03 + 0.02 * rng.standard_normal(596)
    fit = fit_steer(signal, oracle, [np.arange(600)], 0.1)
    assert fit.delay_steps == 4
    assert fit.params["gain"] == pytest.approx(0.8, abs=0.02)
    assert fit.params["bias"] == pytest.approx(0.03, abs=0.005)
    assert fit.params["noise_std"] == pytest.approx(0.02, rel=0.15)


def test_fit_head_recovers_lag_and_gain_on_synthetic_data():
    rng = np.random.default_rng(2)
    gaze = 0.2 * np.sin(np.arange(800) * 0.05) + 0.05 * np.sin(np.arange(800) * 0.31)
    yaw = 0.9 * _lag(gaze, math.exp(-0.1 / 0.4)) + 0.005 * rng.standard_normal(800)
    fit = fit_head(yaw, gaze, [np.arange(800)], 0.1, head_gain=1.5)
    assert fit.params["time_constant"] == pytest.approx(0.4, abs=0.03)
    assert fit.params["gain"] == pytest.approx(1.5 * 0.9, rel=0.03)
    assert fit.params["measurement_noise"] == pytest.approx(0.005, rel=0.2)


def test_calibrate_recovers_the_simulated_humans_delay_and_noise(tmp_path, capsys):
    """A session of the simulated human with a 0.3 s delay and noise 0.05: calibrate finds
    the delay within one step and the noise within 30 %, and its profile feeds a run."""
    source = SimulatedSource(
        "steer", LateralLQR(), PurePursuit(), SteerChannelConfig(delay=0.3, noise_std=0.05)
    )
    session = drive(source, "steer", "continuous", 400, show=False)
    path = tmp_path / "twin.session.parquet"
    session.write(path)
    profile = tmp_path / "twin.toml"
    assert main(["human", "calibrate", str(path), "--out", str(profile)]) == 0
    printed = capsys.readouterr().out
    assert "delay = 3 steps" in printed
    channel, params = load_channel_profile(profile)
    assert channel == "steer"
    assert abs(params["delay"] - 0.3) <= 0.1 + 1e-9
    assert params["noise_std"] == pytest.approx(0.05, rel=0.3)
    assert params["gain"] == pytest.approx(1.0, abs=0.05)


class RandomWheel:
    """A steer device whose input has nothing to do with the road: uniform noise."""

    name, channel, raw_names = "random wheel", "steer", ("axis0",)

    def __init__(self) -> None:
        self._rng = np.random.default_rng(5)

    def handle(self, event):
        return None

    def read(self, state):
        from hfbench.human.sources import Reading

        value = float(self._rng.uniform(-1.0, 1.0))
        return Reading((value,), value)

    def reset(self, rng):
        pass

    def close(self):
        pass


def test_calibrate_refuses_a_session_without_relation_to_the_road(tmp_path, capsys):
    session = drive(RandomWheel(), "steer", "continuous", 400, show=False)
    path = tmp_path / "random.session.parquet"
    session.write(path)
    profile = tmp_path / "random.toml"
    assert main(["human", "calibrate", str(path), "--out", str(profile)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no relation between" in err and "R²" in err
    assert not profile.exists()


def test_channel_profile_reaches_the_runs_expert(tmp_path):
    from hfbench.cli.cmd_run import build_configs
    from hfbench.cli.entry import build_parser
    from hfbench.protocol.builders import make_expert

    profile = tmp_path / "twin.toml"
    profile.write_text('channel = "steer"\n[params]\ndelay = 0.3\nnoise_std = 0.05\n')
    argv = ["run", "--scenario", "curvy_loop", "--obs", "truth", "--steps", "10", "--seeds", "1"]
    args = build_parser().parse_args([*argv, "--channel-profile", str(profile)])
    configs = {c.condition: c for c in build_configs(args)}
    assert dict(configs["steer-discrete"].channel_params) == {"delay": 0.3, "noise_std": 0.05}
    assert configs["head-discrete"].channel_params == ()
    assert "channel_params" not in configs["head-discrete"].to_dict()  # run ids unchanged
    expert = make_expert(configs["steer-discrete"], None)
    assert expert.steer_config == SteerChannelConfig(delay=0.3, noise_std=0.05)


def test_bad_channel_profile_is_one_line_exit_2(tmp_path, capsys):
    profile = tmp_path / "bad.toml"
    profile.write_text('channel = "steer"\n[params]\nreaction = 0.3\n')
    argv = ["run", "--scenario", "curvy_loop", "--steps", "10", "--seeds", "1"]
    assert main([*argv, "--channel-profile", str(profile), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "unknown steer constants reaction" in err and len(err.splitlines()) == 1


# ---------------------------------------------------------------------- replay


def test_replay_writes_one_video_frame_per_step(tmp_path, capsys):
    import cv2

    session = drive(KeyboardSource(), "steer", "continuous", 12, show=False)
    path = tmp_path / "s.session.parquet"
    session.write(path)
    table, meta = read_session(path)
    assert table.num_rows == 12 and meta["channel"] == "steer"
    video = tmp_path / "s.mp4"
    assert main(["human", "replay", str(path), "--video", str(video), "--no-camera"]) == 0
    capture = cv2.VideoCapture(str(video))
    frames = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
    fourcc = int(capture.get(cv2.CAP_PROP_FOURCC)).to_bytes(4, "little").decode().lower()
    capture.release()
    assert frames == 12
    assert fourcc in ("avc1", "h264")  # H.264, which browsers play (not mp4v)


def test_replay_of_a_non_session_is_one_line_exit_2(tmp_path, capsys):
    bogus = tmp_path / "x.session.parquet"
    bogus.write_text("not parquet")
    assert main(["human", "replay", str(bogus)]) == 2
    assert "not a readable Parquet file" in capsys.readouterr().err
