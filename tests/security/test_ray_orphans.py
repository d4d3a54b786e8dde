"""No orphans on the Ray backend: after ``kill -9`` of an ``hfbench run --backend ray``
driver that started its own local Ray, no process of that Ray (GCS, raylet, dashboard,
monitors, the raylet's agents, the workers) remains 10 s later, whether the kill comes while
the runs train or while Ray is still starting (``hfbench.sweep.ray_reaper``, which kills
what writes into the sweep's Ray temp root once the driver has gone)."""

from __future__ import annotations

import contextlib
import importlib.util
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Callable
from pathlib import Path

import pytest

from hfbench.sweep.ray_reaper import reap, writers
from tests.security.test_orphans import GONE_SECONDS, MARKER, _marked

needs_ray = pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="no Ray")

ARGV = ["run", "--scenario", "pendulum", "--seeds", "2", "--steps", "20000",
        "--feedback-steps", "150", "--eval-episodes", "0", "--quiet", "--trainer", "sb3",
        "--backend", "ray"]  # fmt: skip


class RaySweep:
    """An ``hfbench run --backend ray`` driver, its processes found two ways: by a marker in
    their environment (Ray's agents stop showing it once started) and by the files they
    write under the sweep's Ray temp root (every Ray process's logs are there)."""

    def __init__(self, tmp_path: Path) -> None:
        self.marker = uuid.uuid4().hex
        # Ray's socket paths must stay short (108 bytes): a temp base of its own in /tmp.
        self.base = Path(tempfile.mkdtemp(prefix="hfr-", dir="/tmp"))
        env = {**os.environ, MARKER: self.marker, "RAY_TMPDIR": str(self.base)}
        env.pop("RAY_ADDRESS", None)
        self.driver = subprocess.Popen(
            [sys.executable, "-m", "hfbench.cli", *ARGV, "--out", str(tmp_path / "out")],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )

    def processes(self) -> set[int]:
        """The sweep's live processes, the driver and its reaper included."""
        return set(_marked(self.marker)) | set(writers(self.base))

    def ray_workers(self) -> int:
        """Ray worker processes running a task of the sweep."""
        return sum(_title(pid) == "ray::_remote" for pid in self.processes())

    def wait_for(self, ready: Callable[[], bool], seconds: float = 120.0) -> None:
        """Wait until ``ready()`` holds (fails after ``seconds``)."""
        deadline = time.monotonic() + seconds
        while not ready() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert ready(), f"the Ray sweep did not get there: {sorted(map(_title, self.processes()))}"

    def kill_and_wait(self) -> tuple[list[str], str]:
        """``kill -9`` of the driver; what of the sweep lives ``GONE_SECONDS`` later, and
        the driver's stderr."""
        os.kill(self.driver.pid, signal.SIGKILL)
        self.driver.wait()
        deadline = time.monotonic() + GONE_SECONDS
        while (left := self.processes()) and time.monotonic() < deadline:
            time.sleep(0.2)
        names = [f"{pid} {_title(pid)}" for pid in sorted(left)]
        for pid in left:  # leave nothing behind, even when the test fails
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)
        err = self.driver.stderr.read() if self.driver.stderr else ""
        return names, err

    def roots(self) -> list[Path]:
        """The sweep's Ray temp roots (``ray_reaper``)."""
        return sorted(self.base.glob("hfbench-ray-*"))


def _title(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")[0].decode().strip()
    except OSError:
        return "?"


@pytest.fixture
def sweep(tmp_path):
    made = RaySweep(tmp_path)
    yield made
    if made.driver.poll() is None:
        made.kill_and_wait()
    shutil.rmtree(made.base, ignore_errors=True)


@needs_ray
def test_no_ray_process_outlives_a_kill_9_of_the_driver(sweep):
    sweep.wait_for(lambda: sweep.ray_workers() >= 2)  # both runs train in Ray workers
    assert len(sweep.roots()) == 1  # the local Ray lives in a temp root of the sweep's own
    time.sleep(1.0)
    left, err = sweep.kill_and_wait()
    assert left == [], f"orphans after {GONE_SECONDS} s: {left}"
    assert "Traceback" not in err, err
    assert sweep.roots() == []  # the reaper removed the temp root


@needs_ray
@pytest.mark.slow  # two more Ray starts (~6 s each)
@pytest.mark.parametrize(
    "started", ["/raylet", "ray::RuntimeEnvAgent"], ids=["raylet up", "agents up"]
)
def test_no_ray_process_outlives_a_kill_9_during_ray_start(sweep, started):
    # Without the reaper the raylet's agents, started last, would live about a minute.
    sweep.wait_for(lambda: any(started in _title(pid) for pid in sweep.processes()))
    left, err = sweep.kill_and_wait()
    assert left == [], f"orphans after {GONE_SECONDS} s: {left}"
    assert "Traceback" not in err, err


def test_the_reaper_kills_the_writers_under_its_root_and_spares_readers(tmp_path):
    root = tmp_path / "root"
    (root / "logs").mkdir(parents=True)
    log = root / "logs" / "x.out"
    log.touch()
    hold = "import sys, time; f = open(sys.argv[1], sys.argv[2]); time.sleep(60)"
    writer, reader, outside = (
        subprocess.Popen([sys.executable, "-c", hold, str(path), mode])
        for path, mode in ((log, "a"), (log, "r"), (tmp_path / "elsewhere.out", "w"))
    )
    try:
        deadline = time.monotonic() + 10.0
        while writers(root) != [writer.pid] and time.monotonic() < deadline:
            time.sleep(0.05)  # until the writer has opened its file
        assert writers(root) == [writer.pid]  # a reader or a file elsewhere is not Ray's
        assert reap(root) == [writer.pid]
        assert writer.wait(5) == -signal.SIGKILL
        assert reader.poll() is None and outside.poll() is None
    finally:
        for process in (writer, reader, outside):
            process.kill()
            process.wait()
