"""After kill -9 of a whole sweep, the same command finishes only the missing runs, and the
leaderboard equals that of an uninterrupted sweep."""

import json
import os
import signal
import subprocess
import sys
import time

from hfbench.cli.entry import main
from hfbench.records.run_files import load_run

SWEEP = [
    "run",
    "--scenario",
    "pendulum",
    "--seeds",
    "2",
    "--steps",
    "200",
    "--feedback-steps",
    "150",
    "--eval-episodes",
    "1",
    "--quiet",
    "--trainer",
    "sb3",
]
TIMING_FIELDS = ("steps_per_second",)


def comparable(board: dict) -> dict:
    """The leaderboard without wall-clock figures."""
    for entry in board["entries"]:
        for name in TIMING_FIELDS:
            entry.pop(name)
    return board


def test_kill_9_then_rerun_completes_only_missing_runs(tmp_path):
    killed, reference = tmp_path / "killed", tmp_path / "reference"
    command = [
        sys.executable,
        "-m",
        "hfbench.cli",
        *SWEEP,
        "--workers",
        "1",
        "--out",
        str(killed),
    ]
    process = subprocess.Popen(command, start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not list((killed / "runs").glob("*.json")):
        time.sleep(0.2)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    survivors = {p: p.stat().st_mtime_ns for p in (killed / "runs").glob("*.json")}
    assert 1 <= len(survivors) < 6, "the sweep must be killed part-way"
    assert all(load_run(p) is not None for p in survivors), "no half-written .json file"
    assert not (killed / "leaderboard.json").exists()

    assert main([*SWEEP, "--workers", "2", "--out", str(killed)]) == 0
    assert {p: p.stat().st_mtime_ns for p in survivors} == survivors, "finished runs redone"
    assert len(list((killed / "runs").glob("*.json"))) == 6
    assert not list((killed / "runs").glob("*.partial"))

    assert main([*SWEEP, "--workers", "2", "--out", str(reference)]) == 0
    resumed = comparable(json.loads((killed / "leaderboard.json").read_text()))
    uninterrupted = comparable(json.loads((reference / "leaderboard.json").read_text()))
    assert resumed == uninterrupted
