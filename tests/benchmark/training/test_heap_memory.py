"""With freed memory kept in the heap, SAC updates reuse warm pages: a handful of page
faults per update where glibc's defaults gave about a thousand (4 pendulum agents)."""

import resource
import sys

import numpy as np
import pytest
import torch

from hfbench.protocol.config import SACConfig
from hfbench.training.batched.heap_memory import keep_freed_memory
from hfbench.training.batched.sac import AgentSpaces, BatchedSAC

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc only")


def _thread_faults() -> int:
    return resource.getrusage(resource.RUSAGE_THREAD).ru_minflt


def test_updates_fault_in_almost_no_fresh_pages():
    assert keep_freed_memory()
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the faults counted are this thread's
    try:
        spaces = AgentSpaces(4, np.array([-3.0]), np.array([3.0]))
        agents = BatchedSAC(spaces, [0, 1, 2, 3], SACConfig(), 512)
        agents.replay_buffer.fill_random(0)
        for _ in range(3):
            agents.update()
        faults = []
        for _ in range(10):
            before = _thread_faults()
            agents.update()
            faults.append(_thread_faults() - before)
    finally:
        torch.set_num_threads(threads)
    # Measured: a median of 0 to 1 faults per update here, about 900 at glibc's defaults
    # (each update frees and reallocates a few MiB; the heap's growth faults now and then).
    assert float(np.median(faults)) < 50, f"page faults per update: {faults}"
