"""One timing loop for every throughput figure: items done per second of a window."""

from __future__ import annotations

import time
from collections.abc import Callable

WARMUP_SECONDS = 0.5  # [s] uncounted calls before a figure's window


def items_per_second(step: Callable[[], int], seconds: float, warmup: float = 0.0) -> float:
    """Items per second over a window of ``seconds`` (each call of ``step`` returns how many
    it did), after calling it for ``warmup`` seconds [s] uncounted."""
    end = time.perf_counter() + warmup
    while time.perf_counter() < end:
        step()
    count, start = 0, time.perf_counter()
    while (now := time.perf_counter()) - start < seconds:
        count += step()
    return count / (now - start)


def calls_per_second(call: Callable[[], object], seconds: float) -> float:
    """Calls of ``call`` per second over a window of ``seconds`` [s], no warm-up."""

    def one() -> int:
        call()
        return 1

    return items_per_second(one, seconds)
