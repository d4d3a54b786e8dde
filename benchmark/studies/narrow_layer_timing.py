"""The two costs of the update that the CPU's GEMM and allocator add: a last layer of one
output through ``baddbmm`` against ``narrow_linear``, and page faults per update at glibc's
defaults against ``heap_memory.keep_freed_memory``.

``python -m hfbench.studies.narrow_layer_timing [FILE]`` times, on one thread, the forward
pass and both gradients of a last layer of one output on (8, 256, 256) activations (the twin
critics of 4 agents, SB3's batch of 256) both ways, alternating, best of five rounds; then
counts minor page faults per update of 4 pendulum agents in two fresh processes, one at
glibc's defaults and one with freed memory kept (median of 10 updates after 3). Writes JSON
to FILE, or prints it.
"""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Callable
from typing import Any

import torch

from hfbench.records.provenance import git_commit, machine
from hfbench.studies.study_output import write_result

GROUPS, ROWS, WIDTH = 8, 256, 256  # twin critics of 4 agents, SB3's batch, SB3's width
ROUNDS = 5
FAULTS_CHILD = """
import resource, statistics, sys
import numpy as np, torch
import hfbench.training.batched.sac as sac
if sys.argv[1] == "defaults":
    sac.keep_freed_memory = lambda: False
from hfbench.protocol.config import SACConfig
torch.set_num_threads(1)
agents = sac.BatchedSAC(sac.AgentSpaces(4, np.array([-3.0]), np.array([3.0])), [0, 1, 2, 3],
                        SACConfig(), 512)
agents.replay_buffer.fill_random(0)
faults = []
for i in range(13):
    before = resource.getrusage(resource.RUSAGE_THREAD).ru_minflt
    agents.update()
    faults.append(resource.getrusage(resource.RUSAGE_THREAD).ru_minflt - before)
print(statistics.median(faults[3:]))
"""


def _microseconds(call: Callable[[], object], repeats: int = 50) -> float:
    for _ in range(3):
        call()
    start = time.perf_counter()
    for _ in range(repeats):
        call()
    return (time.perf_counter() - start) / repeats * 1e6


def layer_timings() -> dict[str, dict[str, float]]:
    """Best-of-rounds µs of each part of a one-output last layer, ``baddbmm`` way and
    rearranged (``narrow_linear``'s kernels)."""
    g = torch.Generator().manual_seed(0)
    x = torch.randn(GROUPS, ROWS, WIDTH, generator=g)
    w = torch.randn(GROUPS, WIDTH, 1, generator=g) * 0.06
    b = torch.randn(GROUPS, 1, 1, generator=g)
    dy = torch.randn(GROUPS, ROWS, 1, generator=g)
    parts: dict[str, tuple[Callable[[], object], Callable[[], object]]] = {
        "forward": (lambda: torch.baddbmm(b, x, w), lambda: torch.baddbmm(b.mT, w.mT, x.mT).mT),
        "input_gradient": (lambda: torch.bmm(dy, w.mT), lambda: dy * w.mT),
        "weight_gradient": (lambda: torch.bmm(x.mT, dy), lambda: torch.bmm(dy.mT, x).mT),
    }
    times: dict[str, dict[str, list[float]]] = {
        p: {"baddbmm_us": [], "rearranged_us": []} for p in parts
    }
    for _ in range(ROUNDS):
        for part, (plain, rearranged) in parts.items():
            times[part]["baddbmm_us"].append(_microseconds(plain))
            times[part]["rearranged_us"].append(_microseconds(rearranged))
    return {part: {way: min(v) for way, v in ways.items()} for part, ways in times.items()}


def faults_per_update(setting: str) -> float:
    """Median minor page faults per update in a fresh process (``"defaults"`` or
    ``"kept"``)."""
    done = subprocess.run(
        [sys.executable, "-c", FAULTS_CHILD, setting],
        check=True,
        capture_output=True,
        text=True,
    )
    return float(done.stdout.split()[-1])


def measure() -> dict[str, Any]:
    """Both measurements, as one JSON document."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        layer = layer_timings()
    finally:
        torch.set_num_threads(threads)
    return {
        "what": __doc__.split("\n\n")[0].replace("\n", " "),
        "layer_one_output_us": layer,
        "shape": {"groups": GROUPS, "rows": ROWS, "width": WIDTH},
        "page_faults_per_update_median": {
            "glibc_defaults": faults_per_update("defaults"),
            "freed_memory_kept": faults_per_update("kept"),
        },
        "torch_threads": 1,
        "machine": machine(),
        "git_commit": git_commit(),
    }


def main(argv: list[str] | None = None) -> int:
    """Measure and write (or print) the JSON."""
    return write_result(measure(), sys.argv[1:] if argv is None else argv)


if __name__ == "__main__":
    raise SystemExit(main())
