"""Silence what C libraries print straight to the process's stdout and stderr.

pybullet prints its build banner (``pybullet build time: ...``) with C ``printf`` when it is
imported, and more when a client connects or loads its EGL plugin; Python's ``sys.stdout``
never sees it, so only a redirect of file descriptors 1 and 2 keeps it off the user's
terminal.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from collections.abc import Iterator

_LIBC = ctypes.CDLL(None)


@contextlib.contextmanager
def native_output_silenced() -> Iterator[None]:
    """Send file descriptors 1 and 2 to ``/dev/null`` for the duration of the block.

    C's buffered ``stdout`` is flushed before the descriptors are restored, so text a library
    printed into the buffer cannot appear later. Python exceptions raised inside propagate as
    usual (they are not printed here).
    """
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):  # closed or replaced streams
            stream.flush()
    _LIBC.fflush(None)
    saved = [os.dup(1), os.dup(2)]
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        _LIBC.fflush(None)
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)
