"""Bad packets on the opentrack socket are counted, not silently dropped: a datagram of the
wrong size (short, long, empty) or with a NaN or infinite value leaves the pose as it was
and is counted, by why, in the session recording's metadata and in the run file."""

from __future__ import annotations

import json
import math
import socket
import struct
import threading
import time

import numpy as np
import pytest

from hfbench.cli.entry import main
from hfbench.human.axes import load_profile
from hfbench.human.recording import read_session
from hfbench.human.session import HumanSession
from hfbench.human.sources import OPENTRACK_PACKET, OpenTrackSource
from hfbench.records.run_files import load_run
from hfbench.scenarios.envs.driving_env import DrivingConfig, DrivingEnv

GOOD = OPENTRACK_PACKET.pack(1.0, 2.0, 3.0, 10.0, 4.0, 5.0)
WRONG_SIZE = [b"", b"short", GOOD[:-1], GOOD + b"\0", bytes(2000), struct.pack("<6f", *[0.0] * 6)]
NON_FINITE = [
    OPENTRACK_PACKET.pack(1.0, 2.0, 3.0, math.nan, 4.0, 5.0),
    OPENTRACK_PACKET.pack(math.inf, 2.0, 3.0, 10.0, 4.0, 5.0),
    OPENTRACK_PACKET.pack(1.0, 2.0, 3.0, 10.0, 4.0, -math.inf),
    b"\xff" * OPENTRACK_PACKET.size,  # six NaNs with every bit set
]


@pytest.fixture(autouse=True)
def no_display(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")


def _send(port: int, datagrams: list[bytes]) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender:
        for data in datagrams:
            sender.sendto(data, ("127.0.0.1", port))


def _session(source: OpenTrackSource, steps: int, before_step) -> HumanSession:
    env = DrivingEnv("curvy_loop", DrivingConfig(obs="truth"))
    session = HumanSession(
        source, "head", "continuous", bins=50, head_gain=1.5, window_steps=steps,
        realtime_factor=math.inf, show=False, camera=False,
    )  # fmt: skip
    wrapped, expert = session.attach(env)
    wrapped.reset(seed=0)
    expert.reset(np.random.default_rng(0))
    try:
        for step in range(steps):
            before_step(step)
            wrapped.step(expert.act(env))
    finally:
        session.close()
        env.close()
    return session


def test_bad_packets_are_counted_by_kind_in_the_recording(tmp_path):
    source = OpenTrackSource(load_profile("opentrack"), "127.0.0.1", 0)
    batches = {0: [GOOD, *WRONG_SIZE], 1: [*NON_FINITE, GOOD, GOOD]}  # step -> datagrams

    def before_step(step: int) -> None:
        if step in batches:
            _send(source.port, batches[step])
            time.sleep(0.05)  # loopback delivers them before the step reads the socket

    session = _session(source, 3, before_step)
    path = tmp_path / "s.session.parquet"
    session.write(path)
    table, meta = read_session(path)
    summary = meta["summary"]
    assert summary["packets"] == 3
    assert summary["bad_packets"] == len(WRONG_SIZE) + len(NON_FINITE) == 10
    assert summary["bad_packet_kinds"] == {"size": len(WRONG_SIZE), "non_finite": len(NON_FINITE)}
    # the dropped ones changed nothing: every step read the last good pose
    assert all(row["raw"] == [1.0, 2.0, 3.0, 10.0, 4.0, 5.0] for row in table.to_pylist())


def test_a_resumed_session_adds_the_interrupted_recordings_counts(tmp_path):
    source = OpenTrackSource(load_profile("opentrack"), "127.0.0.1", 0)

    def before_step(step: int) -> None:
        if step == 0:
            _send(source.port, [GOOD, b"x"])
            time.sleep(0.05)

    first = _session(source, 2, before_step)
    assert (source.packets, source.bad_packets) == (1, 1)
    path = tmp_path / "s.interrupted.session.parquet"
    first.write(path)
    table, meta = read_session(path)

    again = OpenTrackSource(load_profile("opentrack"), "127.0.0.1", 0)
    session = HumanSession(
        again, "head", "continuous", bins=50, head_gain=1.5, window_steps=4,
        realtime_factor=math.inf, show=False, camera=False,
    )  # fmt: skip
    session.resume(table.to_pylist(), meta, 2)
    _send(again.port, [GOOD, *NON_FINITE[:2]])
    time.sleep(0.05)
    again.read(DrivingEnv("curvy_loop", DrivingConfig(obs="truth")).privileged_state())
    again.close()
    summary = session.summary()
    assert summary["packets"] == 2
    assert summary["bad_packet_kinds"] == {"size": 1, "non_finite": 2}
    assert summary["bad_packets"] == 3


def test_hfbench_run_human_opentrack_records_the_dropped_packets(tmp_path):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    stop = threading.Event()

    def sender() -> None:  # a good, a short and a NaN datagram every 5 ms
        while not stop.wait(0.005):
            _send(port, [GOOD, b"short", NON_FINITE[0]])

    thread = threading.Thread(target=sender, daemon=True)
    thread.start()
    out = tmp_path / "D"
    try:
        code = main(
            [
                "run", "--scenario", "curvy_loop", "--obs", "truth",
                "--conditions", "head-discrete", "--human", f"opentrack:{port}",
                "--seeds", "1", "--steps", "20", "--realtime-factor", "10",
                "--eval-episodes", "0", "--quiet", "--out", str(out),
            ]
        )  # fmt: skip
    finally:
        stop.set()
        thread.join()
    assert code == 0
    (run_file,) = sorted((out / "runs").glob("*.json"))
    run = load_run(run_file)
    assert run is not None, "the run file validates against run.schema.json"
    human = run["human"]
    assert human["packets"] > 0
    kinds = human["bad_packet_kinds"]
    assert kinds["size"] > 0 and kinds["non_finite"] > 0
    assert human["bad_packets"] == kinds["size"] + kinds["non_finite"]
    _, meta = read_session(out / human["session_file"])
    assert meta["summary"]["bad_packet_kinds"] == kinds
    assert json.loads(run_file.read_text())["human"]["bad_packets"] == human["bad_packets"]
