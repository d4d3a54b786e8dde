"""Ctrl-C and SIGTERM held back while a file is written whose writer cannot be interrupted.

torch's zip writer (``torch.save``, and SB3's ``save``, which uses it) turns an exception
raised inside it, such as the ``KeyboardInterrupt`` or ``Terminated`` of a signal handler,
into a ``RuntimeError`` of its own ("unexpected pos ..."): the stop then reads as a crash
with a traceback instead of a clean exit. For the length of the write the two signals are
only noted; when it ends the previous handlers are back and a noted signal is raised again,
so it stops the process as it would have, one write later. (Blocking the signals would not
do: the kernel hands a process-directed signal to any thread that has it unblocked, and
torch's worker threads do.)
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


@contextmanager
def stop_signals_held() -> Iterator[None]:
    """Note SIGINT and SIGTERM during the block and raise them again after it (main thread
    only: Python sets and runs signal handlers there; elsewhere the block does nothing)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    noted: list[int] = []

    def note(signum: int, frame: Any) -> None:
        noted.append(signum)

    # A handler installed outside Python reads as None and cannot be put back: leave it be.
    held = [s for s in STOP_SIGNALS if signal.getsignal(s) is not None]
    previous = {s: signal.signal(s, note) for s in held}
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        for number in dict.fromkeys(noted):
            signal.raise_signal(number)
