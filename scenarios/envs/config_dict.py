"""Frozen config dataclasses from plain dicts, the way highway-env and RL Zoo's
``--env-kwargs`` pass an env's configuration (and the way ``EnvSpec.to_json`` keeps it).

``gymnasium.make("hfbench/CurvyLoop-v2", config={"obs": "truth", "car": {"wheelbase":
2.6}})``: every key must be a field of the dataclass (an unknown key is a ``ValueError``
that names it), a nested dict becomes the field's own dataclass, a list a tuple.
"""

from __future__ import annotations

import dataclasses
import typing
from typing import Any, TypeVar

T = TypeVar("T")


def _is_tuple(annotation: Any) -> bool:
    origin = typing.get_origin(annotation)
    if origin is tuple:
        return True
    return any(_is_tuple(arg) for arg in typing.get_args(annotation) if arg is not type(None))


def _dataclass_in(annotation: Any) -> type | None:
    """The dataclass an annotation names (also inside ``X | None``), or None."""
    if dataclasses.is_dataclass(annotation) and isinstance(annotation, type):
        return annotation
    for arg in typing.get_args(annotation):
        found = _dataclass_in(arg)
        if found is not None:
            return found
    return None


def from_dict(cls: type[T], data: dict[str, Any], where: str = "config") -> T:
    """An instance of the dataclass ``cls`` from a plain dict.

    Args:
        cls: A dataclass whose fields are plain values, tuples or dataclasses.
        data: Field name → value; absent fields take their defaults.
        where: How error messages name the dict (``config``, ``config.car``).

    Raises:
        ValueError: A key that is not a field of ``cls`` (all of them are named).
    """
    hints = typing.get_type_hints(cls)
    known = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(data) - known)
    if unknown:
        raise ValueError(
            f"unknown {where} key(s) {', '.join(map(repr, unknown))} for {cls.__name__} "
            f"(known: {', '.join(sorted(known))})"
        )
    values: dict[str, Any] = {}
    for name, value in data.items():
        annotation = hints[name]
        nested = _dataclass_in(annotation)
        if nested is not None and isinstance(value, dict):
            value = from_dict(nested, value, f"{where}.{name}")
        elif isinstance(value, list) and _is_tuple(annotation):
            value = tuple(value)
        values[name] = value
    return cls(**values)


def to_dict(config: Any) -> dict[str, Any]:
    """The plain, JSON-ready dict of a config dataclass (tuples become lists): the inverse
    of ``from_dict``."""
    import json

    return json.loads(json.dumps(dataclasses.asdict(config)))
