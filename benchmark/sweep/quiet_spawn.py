"""Spawned children that end quietly when the sweep is killed before they have read their
start-up data.

multiprocessing's spawn start method runs ``python -c "from multiprocessing.spawn import
spawn_main; spawn_main(...)"``, and the child first reads its preparation data from a pipe
that the parent writes just after starting it. A parent killed in between (``kill -9``
during a sweep's start-up) leaves the child an empty pipe, and it prints ``EOFError: Ran out
of input`` with a traceback before any of hfbench's code runs there, where
``process_pool.watch_parent`` cannot silence it. Inside ``quiet_orphan_spawns`` each child's
program is wrapped: an ``EOFError`` or ``OSError`` that escapes ``spawn_main`` once the
parent has gone (its parent id changes within ``REPARENT_SECONDS``: the kernel closes a dying
process's files before it re-parents its children) ends the child with the given status and
prints nothing; any other error, or one while the parent lives, propagates as before.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from multiprocessing import spawn
from typing import Any

REPARENT_SECONDS = 1.0  # [s] how long a child that lost its pipe waits to see its parent go

_GUARD = """import os, time
try:
    {program}
except (EOFError, OSError):
    deadline = time.monotonic() + {seconds}
    while os.getppid() == {parent} and time.monotonic() < deadline:
        time.sleep(0.01)
    if os.getppid() != {parent}:
        os._exit({status})
    raise
"""


@contextmanager
def quiet_orphan_spawns(status: int) -> Iterator[None]:
    """While open, processes this one spawns end with ``status`` and print nothing when it
    is killed before they have started (see the module's text)."""
    original = spawn.get_command_line
    parent = os.getpid()

    def guarded(**kwds: Any) -> list[str]:
        command: list[str] = original(**kwds)
        if "-c" not in command:  # a frozen executable takes no program
            return command
        at = command.index("-c") + 1
        command[at] = _GUARD.format(
            program=command[at], seconds=REPARENT_SECONDS, parent=parent, status=status
        )
        return command

    spawn.get_command_line = guarded
    try:
        yield
    finally:
        spawn.get_command_line = original
