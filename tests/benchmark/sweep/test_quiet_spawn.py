"""A spawned child whose parent dies before writing its start-up data ends without a
traceback inside ``quiet_orphan_spawns``, and prints one without it (so the test can fail)."""

import subprocess
import sys

import pytest

MIDDLE = """
import contextlib, os, subprocess, sys
from multiprocessing import spawn
from hfbench.sweep.quiet_spawn import quiet_orphan_spawns
read, write = os.pipe()
guard = quiet_orphan_spawns(1) if sys.argv[1] == "guarded" else contextlib.nullcontext()
with guard:
    command = spawn.get_command_line(pipe_handle=read)
subprocess.Popen(command, pass_fds=(read,))
os._exit(0)  # killed before it writes the child's preparation data
"""


@pytest.mark.skipif(sys.platform == "win32", reason="the posix spawn path")
@pytest.mark.parametrize("mode", ["guarded", "plain"])
def test_an_orphaned_start_prints_nothing_only_when_guarded(mode):
    # stderr reaches EOF once the middle process and the child it started have both ended
    done = subprocess.run(
        [sys.executable, "-c", MIDDLE, mode], capture_output=True, text=True, timeout=60
    )
    if mode == "guarded":
        assert done.stderr == ""
    else:
        assert "EOFError" in done.stderr
