"""A SUMO world in a process of its own, for the second and later traffic envs of a process.

libsumo holds one simulation per process (``hfbench.scenarios.sumo.traffic``), so a batch
of traffic runs in one process cannot give each its own ``TrafficSim``. ``open_traffic``
gives the first traffic env of a process the in-process ``TrafficSim`` and every further
one a ``TrafficProcess``: the same ``TrafficSim`` run in a spawned child, spoken to over a
pipe. Only the SUMO world moves out; the env, its car, its expert, its camera and its
random streams stay where they were, so an oracle reads the true state as before and a
checkpoint's replay restores the world exactly. Each step sends the ego's pose (four
floats) and waits for the background vehicles, ``(n, 4)``: the envs of a batch step their
worlds in turn, in lockstep with the batch; a world's numbers do not depend on which
process it runs in (same libsumo, same ``--seed``, the pose as the same float64).

The child is ``python -c`` importing this module alone (not a spawn of the parent's main
module, which a script without a ``__main__`` guard would run again), in a process group of
its own, its calls and answers pickled over a socket pair (``multiprocessing``'s
``Connection``). Neither Ctrl-C nor the end of the parent leaves a child behind: a
terminal's Ctrl-C does not reach it (its own group; SIGINT ignored, and blocked while it
starts) and the parent closes it; it exits when the pipe closes (the parent ended, however)
and, from a watch thread, within ``PARENT_POLL_SECONDS`` of the parent's end while busy.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import numpy as np

from hfbench.scenarios.sumo.traffic import TrafficSim, TrafficSimBusy

PARENT_POLL_SECONDS = 0.5  # [s] how often a child checks that its parent lives
CLOSE_SECONDS = 5.0  # [s] a closing child gets this long to end libsumo before SIGKILL
_STOP_SIGNALS = {signal.SIGINT, signal.SIGTERM}


class TrafficProcessError(RuntimeError):
    """The SUMO world's process failed a call (libsumo's error, as text) or ended."""


def open_traffic(
    net_file: Path,
    route_file: Path,
    ego_route: tuple[str, ...],
    step_length: float,
    ego_length: float = 4.5,
    ego_width: float = 1.8,
) -> TrafficSim | TrafficProcess:
    """A SUMO world with an externally driven ego: in this process where libsumo is free,
    else in a process of its own. Arguments as ``TrafficSim``'s."""
    args = (Path(net_file), Path(route_file), tuple(ego_route), step_length, ego_length, ego_width)
    try:
        return TrafficSim(*args)
    except TrafficSimBusy:
        return TrafficProcess(*args)


def _watch_parent(parent: int) -> None:
    def exit_when_orphaned() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_SECONDS)
        os._exit(1)  # the parent is gone: nobody reads this world any more

    threading.Thread(target=exit_when_orphaned, name="hfbench-sumo-watch", daemon=True).start()


def serve(fd: int, parent: int) -> None:
    """The child's main: one ``TrafficSim`` built from the first message on the socket
    ``fd``, then its calls, until ``close`` or the end of the pipe.

    Args:
        fd: The child's end of the socket pair.
        parent: The parent's process id (the child exits when it changes).
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _STOP_SIGNALS)
    _watch_parent(parent)
    conn = Connection(fd)
    try:
        sim = TrafficSim(*conn.recv())
    except (EOFError, OSError):
        return
    try:
        while True:
            try:
                name, call_args = conn.recv()
            except (EOFError, OSError):
                return  # the parent closed the pipe or ended
            if name == "close":
                return
            try:
                result = getattr(sim, name)(*call_args)
            except Exception as error:  # libsumo's TraCIException and kin, sent as text
                conn.send(("error", f"{type(error).__name__}: {error}"))
            else:
                conn.send(("ok", result))
    finally:
        sim.close()
        with contextlib.suppress(OSError):
            conn.close()


class TrafficProcess:
    """A ``TrafficSim`` in a spawned child process, with ``TrafficSim``'s methods.

    Args:
        net_file: The ``.net.xml``.
        route_file: The ``.rou.xml`` with the background vehicles.
        ego_route: Edge ids of the ego's route.
        step_length: SUMO step [s], equal to the env's dt.
        ego_length: Ego body length [m].
        ego_width: Ego body width [m].
    """

    def __init__(
        self,
        net_file: Path,
        route_file: Path,
        ego_route: tuple[str, ...],
        step_length: float,
        ego_length: float = 4.5,
        ego_width: float = 1.8,
    ) -> None:
        ours, theirs = socket.socketpair()
        command = [
            sys.executable,
            "-c",
            f"from {__name__} import serve; serve({theirs.fileno()}, {os.getpid()})",
        ]
        # The child inherits the blocked mask and ignores SIGINT before it unblocks: a Ctrl-C
        # while it starts prints no traceback there. Its own process group keeps the
        # terminal's Ctrl-C away from it altogether; the parent closes it.
        previous = signal.pthread_sigmask(signal.SIG_BLOCK, _STOP_SIGNALS)
        try:
            self._process = subprocess.Popen(
                command,
                pass_fds=(theirs.fileno(),),
                process_group=0,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,  # the parent's stdout may be a JSON document
            )
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, previous)
            theirs.close()
        self._conn = Connection(ours.detach())
        self._closed = False
        self._conn.send(
            (Path(net_file), Path(route_file), tuple(ego_route), step_length, ego_length, ego_width)
        )
        self.vehicles = np.zeros((0, 4))
        """Background vehicles (n, 4) of the last reset or step, as ``TrafficSim.vehicles``."""

    @property
    def pid(self) -> int | None:
        """The child's process id (None once it is closed)."""
        return None if self._closed else self._process.pid

    def _call(self, name: str, *args: Any) -> Any:
        if self._closed:
            raise RuntimeError("TrafficProcess is closed")
        try:
            self._conn.send((name, args))
            status, result = self._conn.recv()
        except (EOFError, OSError):
            code = self._wait()
            self.close()
            raise TrafficProcessError(
                f"the SUMO world's process ended (exit status {code})"
            ) from None
        if status == "error":
            raise TrafficProcessError(result)
        return result

    def reset(self, seed: int, x: float, y: float, heading: float, speed: float) -> np.ndarray:
        """``TrafficSim.reset`` in the child; returns the background vehicles (n, 4)."""
        self.vehicles = self._call("reset", seed, float(x), float(y), float(heading), float(speed))
        return self.vehicles

    def step(self, x: float, y: float, heading: float, speed: float) -> np.ndarray:
        """``TrafficSim.step`` in the child; returns the background vehicles (n, 4)."""
        self.vehicles = self._call("step", float(x), float(y), float(heading), float(speed))
        return self.vehicles

    def ego_position(self) -> tuple[float, float]:
        """``TrafficSim.ego_position`` in the child [m]."""
        x, y = self._call("ego_position")
        return float(x), float(y)

    def _wait(self) -> int | None:
        """Wait up to ``CLOSE_SECONDS`` for the child's end; its exit status, or None."""
        try:
            return self._process.wait(CLOSE_SECONDS)
        except subprocess.TimeoutExpired:
            return None

    def close(self) -> None:
        """End the child (it closes libsumo) and wait for it; SIGKILL after
        ``CLOSE_SECONDS``. Idempotent."""
        if self._closed:
            return
        self._closed = True
        with contextlib.suppress(OSError):
            self._conn.send(("close", ()))
        with contextlib.suppress(OSError):
            self._conn.close()
        if self._wait() is None:
            self._process.kill()
            self._process.wait()

    def __del__(self) -> None:  # a garbage-collected env must not leave its world running
        with contextlib.suppress(Exception):
            self.close()
