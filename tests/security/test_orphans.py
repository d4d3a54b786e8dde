"""No orphans: after ``kill -9`` of an ``--trainer sb3`` sweep's parent its workers, the
progress manager and the resource tracker notice and exit within seconds, and a kill during
start-up prints no traceback."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

from tests.conftest import TINY_PENDULUM

GONE_SECONDS = 10.0  # [s] what the issue allows
MARKER = "HFBENCH_ORPHAN_TEST"


def _marked(marker: str) -> list[int]:
    """Live processes whose environment holds the marker: the sweep and its descendants."""
    pids = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                if f"{MARKER}={marker}".encode() in Path(f"/proc/{entry}/environ").read_bytes():
                    pids.append(int(entry))
            except OSError:  # gone meanwhile, or a zombie
                continue
    return pids


def _sweep(tmp_path: Path) -> tuple[subprocess.Popen, str]:
    marker = uuid.uuid4().hex
    argv = [*TINY_PENDULUM, "--seeds", "2", "--steps", "20000", "--out", str(tmp_path / "out")]
    process = subprocess.Popen(
        [sys.executable, "-m", "hfbench.cli", *argv],
        env={**os.environ, MARKER: marker},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    return process, marker


def _kill_and_wait(process: subprocess.Popen, marker: str) -> tuple[list[int], str]:
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    deadline = time.monotonic() + GONE_SECONDS
    while (left := _marked(marker)) and time.monotonic() < deadline:
        time.sleep(0.2)
    for pid in left:  # leave nothing behind, even when the test fails
        os.kill(pid, signal.SIGKILL)
    return left, process.stderr.read() if process.stderr else ""


def _wait_for(marker: str, count: int, seconds: float = 120.0) -> list[int]:
    deadline = time.monotonic() + seconds
    while len(pids := _marked(marker)) < count and time.monotonic() < deadline:
        time.sleep(0.05)
    return pids


def test_workers_exit_after_kill_9_of_the_parent(tmp_path):
    process, marker = _sweep(tmp_path)
    # parent, resource tracker, manager and two workers: training has started
    assert len(_wait_for(marker, 5)) >= 5, "the sweep did not start its workers"
    time.sleep(1.0)
    left, err = _kill_and_wait(process, marker)
    assert left == [], f"orphans after {GONE_SECONDS} s: {left}"
    assert "Traceback" not in err, err


def test_a_kill_during_start_up_prints_no_traceback(tmp_path):
    for children in (2, 3, 4):  # the tracker, the manager, the first worker just spawned
        process, marker = _sweep(tmp_path / str(children))
        _wait_for(marker, children)
        left, err = _kill_and_wait(process, marker)
        assert left == [], f"orphans after {GONE_SECONDS} s: {left}"
        assert "Traceback" not in err and "Error" not in err, err
