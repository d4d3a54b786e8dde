"""Run files on disk: atomic writes, loading, schema validation."""

from __future__ import annotations

import json
import os
import tempfile
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

import jsonschema

RUNS_FOLDER = "runs"
TEMP_SUFFIX = ".partial"


@cache
def schema(name: str) -> dict[str, Any]:
    """A JSON Schema shipped in the package: ``"run"`` or ``"leaderboard"``."""
    text = resources.files("hfbench").joinpath(f"schemas/{name}.schema.json").read_text()
    return json.loads(text)


def validate(document: dict[str, Any], name: str) -> None:
    """Validate a document against a shipped schema.

    Raises:
        jsonschema.ValidationError: It does not conform.
    """
    jsonschema.validate(document, schema(name))


def write_json_atomic(path: Path, document: dict[str, Any]) -> None:
    """Write JSON so that ``path`` is either absent or complete: temp file, fsync, rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, temp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=TEMP_SUFFIX)
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(document, f, indent=1, allow_nan=False)
            f.write("\n")
            f.flush()
            os.fsync(f.fileno())
        os.replace(temp, path)
    except BaseException:
        Path(temp).unlink(missing_ok=True)
        raise


def runs_dir(out: Path) -> Path:
    """Folder of a sweep's run files."""
    return out / RUNS_FOLDER


def load_run(path: Path) -> dict[str, Any] | None:
    """A complete, schema-valid run file, or None (missing, truncated, or invalid)."""
    try:
        document = json.loads(path.read_text())
        validate(document, "run")
    except (OSError, ValueError, jsonschema.ValidationError):
        return None
    return document


def load_runs(folders: list[Path]) -> list[dict[str, Any]]:
    """All valid run files under ``FOLDER/runs/`` of each folder, sorted by file name."""
    runs = []
    for folder in folders:
        for path in sorted(runs_dir(folder).glob("*.json")):
            document = load_run(path)
            if document is not None:
                runs.append(document)
    return runs


def remove_partial_files(out: Path) -> int:
    """Delete temp files left by an interrupted sweep; returns how many there were."""
    stale = list(runs_dir(out).glob(f"*{TEMP_SUFFIX}")) + list(out.glob(f"*{TEMP_SUFFIX}"))
    for path in stale:
        path.unlink(missing_ok=True)
    return len(stale)
