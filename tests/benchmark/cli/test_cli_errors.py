"""Every way a user can get a command wrong: one line on stderr, the documented exit code, no
traceback, no pybullet banner, nothing written. One parametrised test, one case each."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path

import pytest

from hfbench.cli.entry import main
from hfbench.encoders.autoencoder import (
    DEFAULT_WEIGHTS,
    ConvAutoencoder,
    save_weights,
    weights_path,
)
from hfbench.scenarios.render.camera_config import CameraConfig
from hfbench.scenarios.sumo.network import sumo_binary

INTERRUPT_DEADLINE = 60.0  # [s] for the Ctrl-C cases to reach their moment


@dataclass(frozen=True)
class Case:
    """One bad input.

    Attributes:
        argv: The command line, with ``{tmp}`` for the case's folder.
        code: Expected exit code.
        setup: Prepares ``tmp`` (files the command reads), or None.
        interrupt: For a real subprocess sent Ctrl-C: a predicate on its pid that says the
            moment has come; None runs the command in-process.
    """

    argv: tuple[str, ...]
    code: int = 2
    setup: Callable[[Path], None] | None = None
    interrupt: Callable[[int], bool] | None = None


def grid_net(tmp: Path) -> None:
    netgenerate = str(sumo_binary("netgenerate"))
    subprocess.run(
        [netgenerate, "--grid", "--grid.number", "3", "--output-file", str(tmp / "grid.net.xml")],
        check=True,
        capture_output=True,
    )


def existing_file(tmp: Path) -> None:
    (tmp / "sweep" / "runs").mkdir(parents=True)
    (tmp / "file").write_text("keep me\n")


def read_only_folder(tmp: Path) -> None:
    folder = tmp / "ro"
    folder.mkdir()
    # Tests run as root, which ignores permission bits: a read-only mount is read-only for
    # root too.
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(folder)])
    if done.returncode != 0:
        pytest.skip("mount -t tmpfs is not permitted here: no read-only folder for root")


def weights_lacking_a_key(tmp: Path) -> None:
    shipped = weights_path(DEFAULT_WEIGHTS)
    meta = json.loads(shipped.with_suffix(".json").read_text())
    del meta["input_size"]
    shutil.copy(shipped, tmp / "w.pt")
    (tmp / "w.json").write_text(json.dumps(meta))


def mismatched_weights(tmp: Path) -> None:
    """Weights of an 8-latent network whose sidecar claims the shipped 32-latent shape."""
    meta = save_weights(ConvAutoencoder(latent_size=8), tmp / "w.pt", "ab" * 32, CameraConfig())
    (tmp / "w.json").write_text(json.dumps({**meta, "latent_size": 32}))


def _maps(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return ""


def importing_torch(pid: int) -> bool:
    """The command is still importing its modules (torch's library is being mapped)."""
    return "libtorch" in _maps(pid)


def child_starting(pid: int) -> bool:
    """A child of the sweep (manager or worker) is importing its modules: Python is up in it
    but it has not yet reached the code that ignores SIGINT."""
    children = []  # a pool's own thread spawns the workers that replace finished ones
    for task in Path(f"/proc/{pid}/task").glob("*"):
        with suppress(OSError):
            children += (task / "children").read_text().split()
    return any(
        _spawned(int(child)) and "_multiarray_umath" in _maps(int(child)) for child in children
    )


def _spawned(pid: int) -> bool:
    """A child started by multiprocessing's spawn (exec'd; not the fork before the exec)."""
    try:
        return b"spawn_main" in Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return False


PENDULUM = ("run", "--scenario", "pendulum", "--steps", "100", "--out", "{tmp}/out", "--quiet")

CASES = {
    "run-internal-edge": Case(
        ("run", "--net", "{tmp}/grid.net.xml", "--route", ":A0_0", "--out", "{tmp}/out"),
        setup=grid_net,
    ),
    "run-route-with-scenario": Case(("run", "--scenario", "curvy_loop", "--route", "e1")),
    "run-conditions-empty": Case((*PENDULUM, "--conditions", "")),
    "run-conditions-twice": Case((*PENDULUM, "--conditions", "sac,sac")),
    "plot-out-is-a-file": Case(("plot", "{tmp}/sweep", "--out", "{tmp}/file"), setup=existing_file),
    "report-read-only-folder": Case(("report", "{tmp}/ro"), setup=read_only_folder),
    "render-out-is-a-file": Case(
        ("render", "--scenario", "curvy_loop", "--frames", "2", "--out", "{tmp}/file"),
        setup=existing_file,
    ),
    "render-negative-seed": Case(("render", "--scenario", "curvy_loop", "--seed", "-1")),
    "drive-negative-seed": Case(("drive", "--scenario", "curvy_loop", "--seed", "-1")),
    "encoder-eval-metadata-lacks-key": Case(
        ("encoder", "eval", "--name", "{tmp}/w.pt"), setup=weights_lacking_a_key
    ),
    "encoder-eval-mismatched-weights": Case(
        ("encoder", "eval", "--name", "{tmp}/w.pt"), setup=mismatched_weights
    ),
    "ctrl-c-while-importing": Case(PENDULUM, code=130, interrupt=importing_torch),
    "ctrl-c-while-workers-start": Case(
        (*PENDULUM, "--trainer", "sb3", "--workers", "2"),
        code=130,
        interrupt=child_starting,
    ),
    "ctrl-c-while-batched-workers-start": Case(
        (*PENDULUM, "--trainer", "batched", "--workers", "2"),
        code=130,
        interrupt=child_starting,
    ),
}


@contextmanager
def _signals_as_in_a_terminal() -> Iterator[None]:
    """While the command starts, SIGINT is handled and unblocked here, so that it starts with
    SIGINT at its default as from an interactive shell. A test run started in the background
    or under ``nohup`` ignores SIGINT, and a child inherits that (POSIX): the command would
    then rightly ignore the Ctrl-C this test sends."""
    previous_handler = signal.signal(signal.SIGINT, signal.default_int_handler)
    previous_mask = signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous_mask)
        signal.signal(signal.SIGINT, previous_handler)


def _run_interrupted(argv: list[str], moment: Callable[[int], bool]) -> tuple[int, str]:
    """Run the CLI in a new process group and send SIGINT to the whole group (as a terminal's
    Ctrl-C does) once ``moment(pid)`` holds."""
    with _signals_as_in_a_terminal():
        process = subprocess.Popen(
            [sys.executable, "-m", "hfbench.cli", *argv],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
    deadline = time.monotonic() + INTERRUPT_DEADLINE
    while not moment(process.pid) and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.005)
    assert process.poll() is None, "the command ended before the moment to interrupt it"
    os.killpg(process.pid, signal.SIGINT)
    try:
        _, err = process.communicate(timeout=60)
    finally:
        with_group_gone(process.pid)
    return process.returncode, err


def with_group_gone(pgid: int, timeout: float = 20.0) -> None:
    """Wait until no process of the group is left (workers, manager, resource tracker)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.1)
    os.killpg(pgid, signal.SIGKILL)
    raise AssertionError(f"processes of group {pgid} still running {timeout:.0f} s after exit")


@pytest.mark.parametrize("name", CASES)
def test_bad_input_is_one_line(name: str, tmp_path: Path, capfd) -> None:
    case = CASES[name]
    if case.setup is not None:
        case.setup(tmp_path)
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    argv = [a.replace("{tmp}", str(tmp_path)) for a in case.argv]
    try:
        if case.interrupt is not None:
            code, err = _run_interrupted(argv, case.interrupt)
        else:
            try:
                code = main(argv)
            except SystemExit as exit_info:  # argparse's usage errors exit from parse_args
                code = exit_info.code
            err = capfd.readouterr().err
    finally:
        if name == "report-read-only-folder":
            subprocess.run(["umount", str(tmp_path / "ro")], check=False)
    lines = err.strip().splitlines()
    assert code == case.code, err
    assert len(lines) == 1 and lines[0].startswith("hfbench:"), err
    assert "Traceback" not in err and "pybullet build time" not in err
    if case.interrupt is None:
        assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before
        if (tmp_path / "file").exists():
            assert (tmp_path / "file").read_text() == "keep me\n"


def test_pybullet_banner_never_reaches_the_terminal(tmp_path: Path) -> None:
    """pybullet prints its build banner from C at import; the camera silences descriptors 1
    and 2 around import and connect, so neither stream of a driving command shows it."""
    frames = tmp_path / "frames"
    argv = ["render", "--scenario", "curvy_loop", "--frames", "1", "--out", str(frames)]
    done = subprocess.run(
        [sys.executable, "-m", "hfbench.cli", *argv],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "frames" / "frame_0000.png").is_file()
    assert "pybullet build time" not in done.stdout + done.stderr
    assert done.stdout.strip().splitlines() == [f"wrote 1 frames to {tmp_path / 'frames'}/"]
