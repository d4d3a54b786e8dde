"""A sweep that is stopped from outside (SIGTERM) or whose disk fills up: finished runs (and
a batch's checkpoint) are kept, every process of the sweep is gone, and the user reads one
line per event. On both trainers: sb3 (one process per run) and batched (one batch in this
process, or batches in a pool)."""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hfbench.records.run_files import read_run
from tests.benchmark.cli.test_cli_errors import with_group_gone

SWEEP = [
    "run",
    "--trainer",
    "sb3",
    "--scenario",
    "pendulum",
    "--seeds",
    "1",
    "--steps",
    "200",
    "--feedback-steps",
    "100",
    "--eval-episodes",
    "0",
    "--workers",
    "1",
    "--no-save-policy",  # the run files alone are what this test fills the small disk with
    "--quiet",
]
BATCHED_SWEEP = [
    "run",
    "--trainer",
    "batched",
    "--scenario",
    "pendulum",
    "--seeds",
    "1",
    "--steps",
    "200",
    "--feedback-steps",
    "100",
    "--eval-episodes",
    "0",
    "--checkpoint-every",
    "50",
    "--no-save-policy",
    "--quiet",
]
FIRST_FILE_DEADLINE = 240.0  # [s] a loaded machine needs long for torch's first import
RERUN_DEADLINE = 600.0  # [s] the rest of a batch: seconds when idle, minutes when shared


def _start(out: Path, sweep: list[str] = SWEEP) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "hfbench.cli", *sweep, "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def _wait_for_first_run(process: subprocess.Popen, out: Path) -> list[Path]:
    deadline = time.monotonic() + FIRST_FILE_DEADLINE
    while time.monotonic() < deadline and process.poll() is None:
        files = list((out / "runs").glob("*.json"))
        if files:
            return files
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)
    raise AssertionError(f"no run file within {FIRST_FILE_DEADLINE} s: {process.stderr.read()}")


def test_sigterm_to_the_parent_stops_the_sweep_cleanly(tmp_path: Path) -> None:
    out = tmp_path / "out"
    process = _start(out)
    finished = _wait_for_first_run(process, out)
    process.send_signal(signal.SIGTERM)  # the parent alone, as `kill PID` or a scheduler does
    _, err = process.communicate(timeout=60)
    with_group_gone(process.pid)  # workers, multiprocessing manager, resource tracker
    assert process.returncode == 143, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hfbench: terminated:"), err
    kept = list((out / "runs").glob("*.json"))
    assert set(finished) <= set(kept) and len(kept) < 3
    for path in kept:
        read_run(path)  # complete and valid
    assert not list((out / "runs").glob("*.partial"))


def _tmpfs(tmp_path: Path, size: str):
    mount = tmp_path / "disk"
    mount.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(mount)])
    if done.returncode != 0:
        pytest.skip("mount -t tmpfs is not permitted here: no disk to fill")
    yield mount
    subprocess.run(["umount", "-l", str(mount)], check=False)


@pytest.fixture
def small_disk(tmp_path: Path):
    """A 1 MiB tmpfs: the sweep's disk, filled up on purpose mid-sweep."""
    yield from _tmpfs(tmp_path, "1m")


def _fill(disk: Path) -> None:
    with open(disk / "filler", "wb", buffering=0) as f:
        try:
            while True:
                f.write(b"\0" * 4096)
        except OSError as error:
            assert error.errno == errno.ENOSPC


def test_disk_full_mid_sweep_fails_those_runs_in_one_line_each(small_disk: Path) -> None:
    out = small_disk / "out"
    process = _start(out)
    finished = _wait_for_first_run(process, out)
    _fill(small_disk)
    _, err = process.communicate(timeout=FIRST_FILE_DEADLINE)
    with_group_gone(process.pid)
    assert process.returncode == 1, err
    assert "Traceback" not in err
    failed = [line for line in err.splitlines() if " failed: " in line]
    assert failed and all("No space left on device" in line for line in failed), err
    assert all(line.startswith("hfbench: error: ") for line in err.strip().splitlines()), err
    kept = list((out / "runs").glob("*.json"))
    assert set(finished) <= set(kept) and len(kept) + len(failed) == 3, err
    for path in kept:
        read_run(path)
    for name in (p.name.removesuffix(".json") for p in kept):
        assert not any(name in line for line in failed)
    assert not list((out / "runs").glob("*.partial"))


def _wait_for_checkpoint(process: subprocess.Popen, out: Path) -> None:
    deadline = time.monotonic() + FIRST_FILE_DEADLINE
    while time.monotonic() < deadline and process.poll() is None:
        if list((out / "checkpoints").glob("*.pt")):
            return
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)
    raise AssertionError(f"no checkpoint within {FIRST_FILE_DEADLINE} s: {process.stderr.read()}")


@pytest.mark.parametrize("workers", ["1", "2"], ids=["in-process", "pool"])
def test_sigterm_stops_a_batched_sweep_and_a_rerun_resumes_it(tmp_path: Path, workers) -> None:
    out = tmp_path / "out"
    sweep = [*BATCHED_SWEEP, "--workers", workers]
    process = _start(out, sweep)
    _wait_for_checkpoint(process, out)
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=60)
    with_group_gone(process.pid)
    assert process.returncode == 143, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hfbench: terminated: 0 runs complete"), err
    assert not list((out / "runs").glob("*.json"))
    kept = list((out / "checkpoints").glob("*"))
    assert kept and all(p.suffix == ".pt" for p in kept), kept  # no half-written checkpoint

    rerun = _start(out, sweep)
    _, err = rerun.communicate(timeout=RERUN_DEADLINE)
    assert rerun.returncode == 0, err
    assert len(list((out / "runs").glob("*.json"))) == 3
    assert not list((out / "checkpoints").glob("*")), "finished batches leave no checkpoint"


@pytest.fixture
def larger_disk(tmp_path: Path):
    """A 64 MiB tmpfs: room for a batch's checkpoint (networks, optimisers, buffers)."""
    yield from _tmpfs(tmp_path, "64m")


def test_disk_full_during_a_batched_sweep_fails_its_runs_in_one_line_each(larger_disk) -> None:
    out = larger_disk / "out"
    process = _start(out, [*BATCHED_SWEEP, "--workers", "1"])
    _wait_for_checkpoint(process, out)
    _fill(larger_disk)
    _, err = process.communicate(timeout=FIRST_FILE_DEADLINE)
    with_group_gone(process.pid)
    assert process.returncode == 1, err
    assert "Traceback" not in err
    assert all(line.startswith("hfbench: error: ") for line in err.strip().splitlines()), err
    failed = [line for line in err.splitlines() if " failed: " in line]
    assert len(failed) == 3 and all("No space left on device" in line for line in failed), err
    assert not list((out / "runs").glob("*.json"))
    assert not list((out / "checkpoints").glob("*.partial"))


CHILD_MASK_SCRIPT = """
import multiprocessing
from hfbench.sweep.process_pool import signals_blocked

def blocked_signals(sender):
    status = open('/proc/self/status').read()
    sender.send(int(status.split('SigBlk:')[1].split()[0], 16))

if __name__ == '__main__':
    context = multiprocessing.get_context('spawn')
    receiver, sender = context.Pipe(duplex=False)  # a pipe: no resource tracker before the block
    with signals_blocked():
        child = context.Process(target=blocked_signals, args=(sender,))
        child.start()
    print(receiver.recv())
    child.join()
"""


def test_children_start_with_ctrl_c_blocked(tmp_path: Path) -> None:
    """A child spawned in ``signals_blocked`` starts with SIGINT and SIGTERM blocked, also
    when that spawn is the one that starts Python's resource tracker (which unblocks both in
    the spawning thread): a Ctrl-C to the group cannot raise in a child still importing."""
    script = tmp_path / "child_mask.py"
    script.write_text(CHILD_MASK_SCRIPT)
    done = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=120, check=True
    )
    mask = int(done.stdout.split()[-1])
    for signum in (signal.SIGINT, signal.SIGTERM):
        assert mask & (1 << (signum - 1)), f"{signum.name} not blocked in the child: {mask:#x}"
