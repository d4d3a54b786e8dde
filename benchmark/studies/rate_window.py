"""One timing loop for every throughput figure: items done per second of a window."""

from __future__ import annotations

import time
from collections.abc import Callable

WARMUP_SECONDS = 0.5  # [s] uncounted calls before a figure's window


def items_per_second(step: Callable[[], int], seconds: float, warmup: float = 0.0) -> float:
    """Items per second over a window of ``seconds`` (each call of ``step`` returns how many
    it did), after calling it for ``warmup`` seconds [s] uncounted."""
    _warm_until(step, time.monotonic() + warmup)
    return _rate_until(step, time.monotonic() + seconds)


def items_per_second_between(step: Callable[[], int], start: float, seconds: float) -> float:
    """Items per second over the window from ``start`` to ``start + seconds`` of
    ``time.monotonic()`` [s], the clock every process of the machine reads alike, so that
    processes measured together share one window; ``step`` is called uncounted until
    ``start`` (a warm-up), and a call that ends inside the window counts."""
    _warm_until(step, start)
    return _rate_until(step, start + seconds)


def counted(call: Callable[[], object], items: int = 1) -> Callable[[], int]:
    """``call`` as a step of the loops above: each call does ``items`` items."""

    def step() -> int:
        call()
        return items

    return step


def calls_per_second(call: Callable[[], object], seconds: float) -> float:
    """Calls of ``call`` per second over a window of ``seconds`` [s], no warm-up."""
    return items_per_second(counted(call), seconds)


def _warm_until(step: Callable[[], object], end: float) -> None:
    while time.monotonic() < end:
        step()


def _rate_until(step: Callable[[], int], end: float) -> float:
    count, begin = 0, time.monotonic()
    while (now := time.monotonic()) < end:
        count += step()
    return count / (now - begin)
