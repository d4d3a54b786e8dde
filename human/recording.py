"""Session recordings: one Parquet file per session, one row per env step.

Columns (units in brackets): ``step`` (env step of the run), ``episode``, ``episode_step``,
``wall_time`` [s since the session started], ``turn`` (``"expert"``, ``"policy"`` or
``"free"`` after the feedback window), ``raw`` (the device's values, named by the metadata's
``raw_names``), ``signal`` (steering command [-1, 1] or head yaw [rad]), ``command`` (the
channel's steering command before encoding), ``encoded`` (the feedback given; NaN on steps
that are not the expert's), ``executed`` (the encoded command was the executed action),
``steer``, ``throttle`` (the executed action), ``reward``, the car's true state before the
step (``x``, ``y`` [m], ``heading`` [rad], ``speed`` [m/s], ``s`` [m], ``lateral`` [m],
``heading_error`` [rad], ``curvature`` [1/m]), the oracle on the same state
(``oracle_steer`` [-1, 1], ``gaze_yaw`` [rad]), and the timing of real time
(``compute`` [s] spent between steps: policy and gradient step; ``frame`` [s] spent in the
step: device, env, drawing; ``slack`` [s] left before the step's tick, negative when late,
NaN after the feedback window, which runs at full speed).
The file's key-value metadata ``hfbench`` holds a JSON object: device, channel, encoding,
dt, the run's config, the session's summary and more (``HumanSession.write``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from hfbench.scenarios.common.atomic_file import atomic_path
from hfbench.scenarios.common.errors import UserError
from hfbench.scenarios.common.strict_json import parse_json

SESSION_FORMAT = 1
SESSION_SUFFIX = ".session.parquet"
META_KEY = b"hfbench"

FLOAT_COLUMNS = (
    "wall_time",
    "signal",
    "command",
    "encoded",
    "steer",
    "throttle",
    "reward",
    "x",
    "y",
    "heading",
    "speed",
    "s",
    "lateral",
    "heading_error",
    "curvature",
    "oracle_steer",
    "gaze_yaw",
    "compute",
    "frame",
    "slack",
)
SCHEMA = pa.schema(
    [
        ("step", pa.int64()),
        ("episode", pa.int64()),
        ("episode_step", pa.int64()),
        ("turn", pa.string()),
        ("raw", pa.list_(pa.float64())),
        ("executed", pa.bool_()),
        *[(name, pa.float64()) for name in FLOAT_COLUMNS],
    ]
)


def write_session(path: Path, rows: list[dict[str, Any]], meta: dict[str, Any]) -> None:
    """Write a session atomically: ``path`` is either absent or complete.

    Args:
        path: Target file (``*.session.parquet``).
        rows: One dict per step with every column of ``SCHEMA``.
        meta: JSON-ready metadata (stored under ``hfbench``, with ``format`` added).
    """
    columns = {field.name: [row[field.name] for row in rows] for field in SCHEMA}
    table = pa.table(columns, schema=SCHEMA)
    text = json.dumps({"format": SESSION_FORMAT, **meta}, allow_nan=False)
    table = table.replace_schema_metadata({META_KEY: text.encode()})
    with atomic_path(path) as temp:
        pq.write_table(table, temp)


def read_session(path: Path) -> tuple[pa.Table, dict[str, Any]]:
    """A session's table and metadata.

    Raises:
        UserError: Missing file, not Parquet, or not an hfbench session (no metadata, not
            strict JSON, or columns other than ``SCHEMA``'s).
    """
    if not path.is_file():
        raise UserError(f"no such session file: {path}")
    try:
        table = pq.read_table(path)
    except (pa.ArrowInvalid, OSError) as error:
        raise UserError(f"{path} is not a readable Parquet file: {error}") from None
    raw_meta = (table.schema.metadata or {}).get(META_KEY)
    if raw_meta is None:
        raise UserError(f"{path} is not an hfbench session (no 'hfbench' metadata)")
    try:  # a session may come from someone else: strict JSON, no NaN, bounded nesting
        meta = parse_json(raw_meta)
    except ValueError:
        raise UserError(f"{path} is not an hfbench session (its metadata is not JSON)") from None
    if not isinstance(meta, dict):
        raise UserError(f"{path} is not an hfbench session (its metadata is no JSON object)")
    if not table.schema.remove_metadata().equals(SCHEMA):
        raise UserError(f"{path} is not an hfbench session (its columns differ from a session's)")
    if meta.get("format") != SESSION_FORMAT:
        raise UserError(f"{path}: session format {meta.get('format')!r} is not {SESSION_FORMAT}")
    return table, meta
