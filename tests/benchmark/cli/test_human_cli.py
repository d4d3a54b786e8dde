"""``hfbench run --human``: a real-time session trains SAC on feedback from a device (here
an opentrack UDP sender on 127.0.0.1 and the simulated human), writes the run file and the
session recording; bad pairings are one line and exit 2."""

from __future__ import annotations

import contextlib
import json
import math
import socket
import threading

import numpy as np
import pytest

from hfbench.cli.entry import main
from hfbench.human.recording import read_session
from hfbench.human.sources import OPENTRACK_PACKET
from hfbench.oracles.human_model.encodings import encode
from hfbench.oracles.human_model.quantizer import Quantizer
from hfbench.records.run_files import load_run


@pytest.fixture(autouse=True)
def no_display(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class OpenTrackSender(threading.Thread):
    """Sends opentrack datagrams to 127.0.0.1:port every 5 ms, yaw = -8° + 0.01° * k."""

    def __init__(self, port: int) -> None:
        super().__init__(daemon=True)
        self.port = port
        self.stop = threading.Event()
        self.sent: set[float] = set()

    def run(self) -> None:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender:
            k = 0
            while not self.stop.wait(0.005):
                yaw = round(-8.0 + 0.01 * (k % 1600), 2)
                self.sent.add(yaw)
                sender.sendto(
                    OPENTRACK_PACKET.pack(0.0, 0.0, 0.0, yaw, 0.0, 0.0), ("127.0.0.1", self.port)
                )
                k += 1


def run_head_session(tmp_path, steps: int) -> tuple[dict, list[dict], dict, set[float], int]:
    port = free_udp_port()
    sender = OpenTrackSender(port)
    sender.start()
    out = tmp_path / "D"
    try:
        code = main(
            [
                "run", "--scenario", "curvy_loop", "--obs", "truth",
                "--conditions", "head-discrete", "--human", f"opentrack:{port}",
                "--seeds", "1", "--steps", str(steps), "--realtime-factor", "10",
                "--eval-episodes", "0", "--quiet", "--out", str(out),
            ]
        )  # fmt: skip
    finally:
        sender.stop.set()
        sender.join()
    assert code == 0
    (run_file,) = sorted((out / "runs").glob("*.json"))
    run = load_run(run_file)
    assert run is not None, "the run file validates against run.schema.json"
    table, meta = read_session(out / run["human"]["session_file"])
    return run, table.to_pylist(), meta, sender.sent, port


def check_expert_steps_came_from_udp(run, rows, meta, sent, port, steps) -> None:
    assert run["human"]["device"] == f"opentrack:{port}"
    assert run["human"]["packets"] > 0
    executed = [r for r in rows if r["executed"]]
    assert len(rows) == steps
    assert len(executed) == run["summary"]["expert_steps"] == run["human"]["device_steps_executed"]
    assert len(executed) == steps // 2  # the window covers the run: every even step
    quantizer, rng = Quantizer(-1.0, 1.0, meta["bins"]), np.random.default_rng(0)
    from_udp = [r for r in executed if not math.isnan(r["raw"][3])]
    assert len(from_udp) >= 0.9 * len(executed)  # the first steps may precede the first packet
    for row in from_udp:
        yaw = row["raw"][3]
        assert yaw in sent  # a value the sender sent
        signal = math.radians(math.copysign(max(abs(yaw) - 0.5, 0.0), yaw))  # opentrack.toml
        command = min(max(meta["head_gain"] * signal, -1.0), 1.0)
        feedback = encode(command, "discrete", "head", quantizer, rng)
        assert row["encoded"] == pytest.approx(feedback)
        assert row["steer"] == pytest.approx(feedback, abs=1e-6)  # it was the executed action
    assert all(r["turn"] == ("expert" if r["step"] % 2 == 0 else "policy") for r in rows)


def test_opentrack_session_short(tmp_path):
    run, rows, meta, sent, port = run_head_session(tmp_path, 120)
    check_expert_steps_came_from_udp(run, rows, meta, sent, port, 120)


@pytest.mark.slow
def test_opentrack_session_as_the_issue_asks(tmp_path):
    """The issue's command: head-discrete, opentrack, 300 steps at 10x real time."""
    run, rows, meta, sent, port = run_head_session(tmp_path, 300)
    check_expert_steps_came_from_udp(run, rows, meta, sent, port, 300)


TINY = ["--scenario", "curvy_loop", "--obs", "truth", "--seeds", "1", "--steps", "10"]


@pytest.mark.parametrize(
    ("device", "condition", "message"),
    [
        ("keyboard", "head-discrete", "gives steer feedback; condition 'head-discrete' needs head"),
        ("wheel", "head-continuous", "gives steer feedback"),
        ("opentrack", "steer-discrete", "gives head feedback; condition 'steer-discrete' needs"),
        ("gamepad", "sac", "has none"),
        ("gamepad", "steer-discrete", "no joystick found"),
        ("trackball", "steer-discrete", "unknown --human device"),
    ],
)
def test_wrong_device_is_one_line_exit_2(tmp_path, capsys, device, condition, message):
    argv = ["run", *TINY, "--conditions", condition, "--human", device, "--out", str(tmp_path)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not list(tmp_path.glob("runs/*"))


def test_human_with_ray_backend_is_one_line_exit_2(tmp_path, capsys):
    argv = ["run", *TINY, "--conditions", "steer-discrete", "--human", "keyboard"]
    assert main([*argv, "--backend", "ray", "--out", str(tmp_path)]) == 2
    assert "--backend local" in capsys.readouterr().err


def test_simulated_human_session_is_recorded_next_to_the_run_file(tmp_path):
    out = tmp_path / "D"
    argv = ["run", *TINY[:-1], "40", "--conditions", "steer-continuous", "--human", "simulated"]
    argv += ["--period", "3", "--expert-acts", "2"]  # the session follows the trainer's schedule
    assert (
        main(
            [
                *argv,
                "--realtime-factor",
                "inf",
                "--eval-episodes",
                "0",
                "--quiet",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    (run_file,) = sorted((out / "runs").glob("*.json"))
    run = json.loads(run_file.read_text())
    session = out / run["human"]["session_file"]
    assert session.name == run_file.name.removesuffix(".json") + ".session.parquet"
    table, meta = read_session(session)
    assert table.num_rows == 40 and meta["run_id"] == run["run_id"]
    rows = table.to_pylist()
    assert [r["turn"] for r in rows] == ["expert" if k % 3 < 2 else "policy" for k in range(40)]
    assert [r["executed"] for r in rows] == [k % 3 < 2 for k in range(40)]
    assert run["human"]["realtime_factor"] is None
    assert run["config"]["human"] == "simulated"
    # Run again: complete runs are skipped, the recording stays as it was.
    before = session.stat().st_mtime_ns
    assert (
        main(
            [
                *argv,
                "--realtime-factor",
                "inf",
                "--eval-episodes",
                "0",
                "--quiet",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert session.stat().st_mtime_ns == before


@pytest.mark.parametrize("quiet", [True, False], ids=["quiet", "not-quiet"])
def test_a_human_session_ends_cleanly_with_and_without_quiet(tmp_path, capsys, quiet):
    """Without ``--conditions``, ``--human`` runs a session per condition of the device's
    channel and the baseline; without ``--quiet`` each session's line and the leaderboard
    are printed (the session line once crashed on a dict)."""
    out = tmp_path / "D"
    argv = ["run", *TINY[:-1], "30", "--human", "simulated", "--realtime-factor", "inf"]
    argv += ["--eval-episodes", "0", "--out", str(out), *(["--quiet"] if quiet else [])]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    runs = sorted(p.name.split("__")[1] for p in (out / "runs").glob("*.json"))
    assert runs == sorted(["sac", "steer-continuous", "steer-discrete", "head-continuous",
                           "head-discrete"])  # fmt: skip
    assert len(list((out / "runs").glob("*.session.parquet"))) == 4  # none for the baseline
    if quiet:
        assert printed == ""
    else:
        assert printed.count("session ") == 4 and "leaderboard:" in printed
        assert "steer-discrete" in printed.split("leaderboard (")[-1]  # the table itself


def test_human_flags_without_human_are_one_line_exit_2(tmp_path, capsys):
    argv = ["run", *TINY, "--conditions", "steer-discrete", "--out", str(tmp_path)]
    assert main([*argv, "--realtime-factor", "10"]) == 2
    assert "need --human" in capsys.readouterr().err
    assert main([*argv, "--human", "keyboard", "--realtime-factor", "0"]) == 2
    assert "--realtime-factor must be > 0" in capsys.readouterr().err


def test_a_persons_runs_never_share_run_id_or_protocol_with_the_simulated_human():
    from hfbench.cli.cmd_run import build_configs
    from hfbench.cli.entry import build_parser

    argv = ["run", *TINY, "--conditions", "steer-discrete"]
    (simulated,) = build_configs(build_parser().parse_args(argv))
    (person,) = build_configs(build_parser().parse_args([*argv, "--human", "wheel"]))
    assert person.human == "wheel" and simulated.human is None
    assert "human" not in simulated.to_dict()  # existing run ids unchanged
    assert person.run_id() != simulated.run_id()
    assert person.protocol_id() != simulated.protocol_id()


def test_esc_stops_a_session_keeping_its_recording_and_no_run_file(tmp_path, capsys):
    import pygame

    stop = threading.Event()

    def press_esc() -> None:  # until the session's window is up to receive it
        while not stop.wait(0.05):
            with contextlib.suppress(pygame.error):  # no window yet
                pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_ESCAPE))

    presser = threading.Thread(target=press_esc, daemon=True)
    presser.start()
    out = tmp_path / "D"
    argv = ["run", *TINY[:-1], "1000", "--conditions", "steer-discrete", "--human", "keyboard"]
    try:
        code = main([*argv, "--eval-episodes", "0", "--quiet", "--out", str(out)])
    finally:
        stop.set()
        presser.join()
    assert code == 130
    assert not list(out.glob("runs/*.json"))
    (recording,) = out.glob("runs/*.interrupted.session.parquet")
    table, _ = read_session(recording)
    assert table.num_rows < 1000


def test_an_interrupted_session_resumes_where_it_stopped(tmp_path, capsys):
    """Esc after a few seconds stops the session (exit 130, recording and checkpoint
    kept); the same command again resumes it at that step and completes the run, with the
    participant and the notes in the recording and the run file."""
    import pygame

    out = tmp_path / "D"
    argv = ["run", *TINY[:-1], "200", "--feedback-steps", "200", "--conditions", "steer-discrete",
            "--human", "simulated", "--eval-episodes", "0", "--out", str(out),
            "--participant", "P07", "--session-notes", "left-handed; second visit"]  # fmt: skip
    stop = threading.Event()

    def press_esc_later() -> None:  # 2 s after the window is up (SAC is built after it)
        while pygame.display.get_surface() is None and not stop.wait(0.01):
            pass
        stop.wait(2.0)
        while not stop.wait(0.02):
            with contextlib.suppress(pygame.error):
                pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_ESCAPE))

    presser = threading.Thread(target=press_esc_later, daemon=True)
    presser.start()
    try:
        assert main([*argv, "--realtime-factor", "2", "--quiet"]) == 130
    finally:
        stop.set()
        presser.join()
    (interrupted,) = out.glob("runs/*.interrupted.session.parquet")
    stopped_at = read_session(interrupted)[0].num_rows
    assert 0 < stopped_at < 200
    assert list(out.glob("checkpoints/*.session/model.zip"))
    capsys.readouterr()

    assert main([*argv, "--realtime-factor", "inf"]) == 0
    assert f"at step {stopped_at}" in capsys.readouterr().out
    (run_file,) = [p for p in out.glob("runs/*.json")]
    run = load_run(run_file)
    assert run is not None
    table, meta = read_session(out / run["human"]["session_file"])
    rows = table.to_pylist()
    assert [r["step"] for r in rows] == list(range(200))  # no step lost or repeated
    assert meta["resumed_at_steps"] == run["human"]["resumed_at_steps"] == [stopped_at]
    assert meta["participant"] == run["human"]["participant"] == "P07"
    assert meta["notes"] == "left-handed; second visit"
    assert run["summary"]["expert_steps"] == 100 == sum(r["executed"] for r in rows)
    assert not list(out.glob("runs/*.interrupted.session.parquet"))
    assert not list(out.glob("checkpoints/*.session"))
    # Another participant in the same folder is refused, not skipped silently.
    assert main([*argv[:-4], "--participant", "P08", "--realtime-factor", "inf"]) == 2
    assert "give each participant their own --out" in capsys.readouterr().err


def test_devices_lists_what_pygame_sees_headless(capsys):
    from hfbench.human.sources import list_joysticks

    assert main(["human", "devices", "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert len(listed) == len(list_joysticks())  # zero on a machine without one: exit 0 too
    assert main(["human", "devices"]) == 0
    assert capsys.readouterr().out.strip()


def test_joystick_choice_by_index_or_name():
    from hfbench.human.sources import JoystickInfo, pick_joystick
    from hfbench.scenarios.common.errors import UserError

    pads = [JoystickInfo(0, "Xbox Wireless Controller", "g0", 6, 11, 1),
            JoystickInfo(1, "Logitech G29 Driving Force", "g1", 6, 25, 1)]  # fmt: skip
    assert pick_joystick(pads, None).index == 0
    assert pick_joystick(pads, "1").name.startswith("Logitech")
    assert pick_joystick(pads, "g29").index == 1
    for bad, message in (("2", "no such device"), ("o", "matches 2 devices"),
                         ("wheel", "matches no device")):  # fmt: skip
        with pytest.raises(UserError, match=message):
            pick_joystick(pads, bad)
    with pytest.raises(UserError, match="no joystick found"):
        pick_joystick([], "0")


def test_joystick_flag_needs_a_joystick_device(tmp_path, capsys):
    argv = ["run", *TINY, "--conditions", "head-discrete", "--human", "opentrack"]
    assert main([*argv, "--joystick", "0", "--out", str(tmp_path)]) == 2
    assert "--joystick applies to --human gamepad or wheel" in capsys.readouterr().err
    argv = ["run", *TINY, "--conditions", "steer-discrete", "--human", "wheel"]
    assert main([*argv, "--joystick", "no such wheel", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "joystick" in err


def test_a_run_shorter_than_the_feedback_window_warns_in_one_line(tmp_path, capsys):
    argv = ["run", *TINY, "--conditions", "steer-discrete", "--human", "simulated",
            "--realtime-factor", "inf", "--eval-episodes", "0", "--out", str(tmp_path)]  # fmt: skip
    assert main(argv) == 0
    warnings = [line for line in capsys.readouterr().err.splitlines() if "warning" in line]
    assert len(warnings) == 1 and "covers the whole run (10 steps)" in warnings[0]
    assert main([*argv, "--feedback-steps", "4"]) == 0  # a window inside the run: no warning
    assert "warning" not in capsys.readouterr().err
