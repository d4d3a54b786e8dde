"""Shared helpers of the test suite."""

from __future__ import annotations

import json
import signal
from pathlib import Path

import pytest

from hfbench.cli.entry import main

TINY_PENDULUM = [
    "run",
    "--scenario",
    "pendulum",
    "--seeds",
    "1",
    "--steps",
    "200",
    "--feedback-steps",
    "150",
    "--eval-episodes",
    "1",
    "--workers",
    "2",
    "--quiet",
    "--trainer",
    "sb3",
]


def episode_returns(folder: Path) -> dict[str, list[float]]:
    """Per-episode training returns of every run file in a sweep folder, by file name."""
    return {
        p.name: json.loads(p.read_text())["episodes"]["returns"]
        for p in sorted((folder / "runs").glob("*.json"))
    }


@pytest.fixture(scope="session")
def tiny_sweep(tmp_path_factory) -> Path:
    """A finished tiny pendulum sweep (3 conditions x 1 seed x 200 steps)."""
    out = tmp_path_factory.mktemp("tiny-sweep")
    assert main([*TINY_PENDULUM, "--out", str(out)]) == 0
    return out


@pytest.fixture(autouse=True)
def _stop_signals_as_a_terminal_leaves_them():
    """Each test starts with SIGINT and SIGTERM unblocked and SIGINT raising
    KeyboardInterrupt: a child process inherits the mask and an ignored SIGINT, and the
    Ctrl-C tests' children must see the signal."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
