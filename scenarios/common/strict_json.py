"""Strict JSON for files that may come from someone else: finite numbers only, integers
within 64 bits, bounded nesting (a file of 200,000 brackets is one invalid document rather
than a ``RecursionError``)."""

from __future__ import annotations

import json
import math
from typing import Any

MAX_JSON_DEPTH = 64  # levels of nesting; a run file has 5
MAX_JSON_INTEGER = 2**63  # larger integers are no count, step or seed of a run


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):  # 1e400
        raise ValueError(f"number {text[:20]} is not finite")
    return value


def _bounded_int(text: str) -> int:
    value = int(text)
    if abs(value) >= MAX_JSON_INTEGER:
        raise ValueError(f"integer {text[:20]}... is out of range")
    return value


def _no_constant(name: str) -> float:
    raise ValueError(f"{name} is not a finite number")


def nesting_depth(document: Any) -> int:
    """Levels of nesting of parsed JSON (a scalar: 0), counted without recursion."""
    depth, level = 0, [(document, 1)]
    while level:
        value, d = level.pop()
        if isinstance(value, dict | list):
            depth = max(depth, d)
            items = value.values() if isinstance(value, dict) else value
            level.extend((item, d + 1) for item in items if isinstance(item, dict | list))
    return depth


def parse_json(text: str | bytes, max_depth: int = MAX_JSON_DEPTH) -> Any:
    """Parse JSON strictly: no NaN, Infinity or numbers that overflow to them (``1e400``),
    no integer beyond 64 bits, at most ``max_depth`` levels of nesting.

    Args:
        text: The document (bytes are decoded as UTF-8, as ``json.loads`` does).
        max_depth: Most levels of nesting accepted (1 or more).

    Raises:
        ValueError: Not such JSON (``json.JSONDecodeError`` and ``UnicodeDecodeError``
            included), one line.
    """
    try:
        document = json.loads(
            text, parse_float=_finite_float, parse_int=_bounded_int, parse_constant=_no_constant
        )
    except RecursionError:  # the C decoder's own limit, below max_depth of Python frames
        raise ValueError(f"nested deeper than {max_depth} levels") from None
    if nesting_depth(document) > max_depth:
        raise ValueError(f"nested deeper than {max_depth} levels")
    return document
