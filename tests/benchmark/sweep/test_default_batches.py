"""Without --workers the batched trainer gets one batch per core on the CPU."""

from __future__ import annotations

import os

from hfbench.sweep.orchestrator import default_batches
from hfbench.sweep.work_units import SweepOptions


def test_one_batch_per_core_on_the_cpu_and_one_elsewhere() -> None:
    assert default_batches(SweepOptions()) == (os.cpu_count() or 1)
    assert default_batches(SweepOptions(device="cuda")) == 1
    assert default_batches(SweepOptions(backend="ray")) == 1
