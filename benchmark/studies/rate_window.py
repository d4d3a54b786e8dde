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


def items_per_second_between(step: Callable[[], int], start: float, seconds: float) -> float:
    """Items per second over the window from ``start`` to ``start + seconds`` of
    ``time.monotonic()`` [s], the clock every process of the machine reads alike, so that
    processes measured together share one window; ``step`` is called uncounted until
    ``start`` (a warm-up), and a call that ends inside the window counts."""
    while time.monotonic() < start:
        step()
    count, begin = 0, time.monotonic()
    while (now := time.monotonic()) < start + seconds:
        count += step()
    return count / (now - begin)
