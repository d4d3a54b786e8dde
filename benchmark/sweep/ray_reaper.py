"""The local Ray's reaper: once the sweep's driver has ended, ``kill -9`` included, no process
of the Ray it started lives on.

Ray ties the processes ``ray.init`` starts (GCS, raylet, dashboard, monitors) to the driver
(Linux: ``PR_SET_PDEATHSIG``), and the raylet kills the driver's workers when the driver
dies, but the agents the raylet starts (``ray::DashboardAgent``, ``ray::RuntimeEnvAgent``)
wait for the dead GCS for about a minute before they exit, and longer when the driver dies
during ``ray.init`` (``docs/design-notes.md``, "No orphans on the Ray backend").

So the driver gives its local Ray a temp root of its own (``ray.init(_temp_dir=ROOT)``) and
starts this program first, with a pipe on its stdin that only the driver holds. The pipe
ends when the driver ends, however it ends; the reaper then kills every process that writes
into ``ROOT`` (every Ray process's stdout and stderr are files of its session's ``logs``),
until none is left, and removes ``ROOT``. Linux only (it reads ``/proc``).

Run as a script, ``python -I ray_reaper.py ROOT``: it imports nothing of hfbench.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

REAP_SECONDS = 5.0  # [s] the longest the reaper goes on finding processes to kill
SCAN_SECONDS = 0.1  # [s] between two scans of /proc
_PIPES: list[int] = []  # the write ends, never closed: the kernel closes them at the exit


def writers(root: Path) -> list[int]:
    """Processes (of this user, other than this one) with a file under ``root`` open for
    writing; a reader (``tail -f`` on a log) is left alone.

    Args:
        root: An absolute folder.
    """
    prefix = str(root) + os.sep
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit() or int(entry) == os.getpid():
            continue
        try:
            for fd in os.listdir(f"/proc/{entry}/fd"):
                if not os.readlink(f"/proc/{entry}/fd/{fd}").startswith(prefix):
                    continue
                if _open_for_writing(Path(f"/proc/{entry}/fdinfo/{fd}")):
                    found.append(int(entry))
                    break
        except (OSError, ValueError):  # gone meanwhile, or not ours
            continue
    return found


def _open_for_writing(fdinfo: Path) -> bool:
    """Whether the descriptor that ``/proc/PID/fdinfo/FD`` describes was opened to write."""
    for line in fdinfo.read_text().splitlines():
        key, _, value = line.partition(":")
        if key == "flags":
            return int(value.strip(), 8) & os.O_ACCMODE in (os.O_WRONLY, os.O_RDWR)
    return False


def reap(root: Path, seconds: float = REAP_SECONDS) -> list[int]:
    """Kill (``SIGKILL``) every process ``writers`` finds, scan after scan, until two scans
    in a row find none or ``seconds`` have passed; returns the process ids killed."""
    killed: list[int] = []
    deadline = time.monotonic() + seconds
    quiet = 0
    while quiet < 2 and time.monotonic() < deadline:
        pids = writers(root)
        quiet = 0 if pids else quiet + 1
        for pid in pids:
            try:
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
            except OSError:  # gone meanwhile
                pass
        time.sleep(SCAN_SECONDS)
    return killed


def start_reaper(root: Path) -> subprocess.Popen[bytes]:
    """Start the reaper of ``root`` for this process (before ``ray.init``).

    It runs in a session of its own (a Ctrl-C in the terminal goes to the driver, which
    stops the sweep; the reaper then finds nothing left and removes ``root``). The pipe's
    write end is a bare descriptor kept open for the life of the process: a file object
    would be closed while the interpreter shuts down, before this process has ended.

    Args:
        root: The local Ray's temp root, an absolute folder that exists.
    """
    read_end, write_end = os.pipe()  # both not inheritable: no other child holds them
    try:
        process = subprocess.Popen(
            [sys.executable, "-I", str(Path(__file__).resolve()), str(root)],
            stdin=read_end,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
    except BaseException:
        os.close(write_end)
        raise
    finally:
        os.close(read_end)
    _PIPES.append(write_end)
    return process


def main(argv: list[str]) -> int:
    """``ray_reaper.py ROOT``: wait for stdin's end and the driver's (its parent's), reap
    ``ROOT``'s writers, remove it."""
    root = Path(argv[1]).resolve()
    driver = os.getppid()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    while sys.stdin.buffer.read(4096):  # the driver never writes: this returns at its end
        pass
    while os.getppid() == driver:  # an orphan is re-parented: the driver has ended
        time.sleep(SCAN_SECONDS)
    reap(root)
    shutil.rmtree(root, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
