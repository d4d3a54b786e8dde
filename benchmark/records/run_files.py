"""Run files on disk: atomic writes, loading, schema validation.

Run files come from shared results folders and are not trusted (``SECURITY.md``): a file
is valid only where it parses as strict JSON (``scenarios.common.strict_json``: finite
numbers, integers within 64 bits, bounded nesting), matches the run schema and names
conditions of the condition table.
"""

from __future__ import annotations

import contextlib
import json
import tempfile
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any, TextIO

import jsonschema

from hfbench.protocol.conditions import CONDITIONS
from hfbench.records.untrusted_files import UntrustedFileError, read_text
from hfbench.scenarios.common.atomic_file import TEMP_SUFFIX, atomic_open
from hfbench.scenarios.common.errors import UserError
from hfbench.scenarios.common.strict_json import parse_json

RUNS_FOLDER = "runs"


@cache
def schema(name: str) -> dict[str, Any]:
    """A JSON Schema shipped in the package: ``"run"`` or ``"leaderboard"``."""
    text = resources.files("hfbench.records").joinpath(f"schemas/{name}.schema.json").read_text()
    return json.loads(text)


@cache
def _validator(name: str) -> Any:
    """The checked, compiled validator of a shipped schema (``jsonschema.validate`` checks
    and compiles the schema on every call: six times the cost of validating a run file)."""
    shipped = schema(name)
    validator_class = jsonschema.validators.validator_for(shipped)
    validator_class.check_schema(shipped)
    return validator_class(shipped)


def validate(document: dict[str, Any], name: str) -> None:
    """Validate a document against a shipped schema.

    Raises:
        jsonschema.ValidationError: It does not conform (the most relevant error, as
            ``jsonschema.validate`` picks it).
    """
    error = jsonschema.exceptions.best_match(_validator(name).iter_errors(document))
    if error is not None:
        raise error


def write_json_atomic(path: Path, document: dict[str, Any]) -> None:
    """Write JSON so that ``path`` is either absent or complete: temp file, fsync, rename."""
    with atomic_open(path, "w") as f:
        json.dump(document, f, indent=1, allow_nan=False)
        f.write("\n")


def runs_dir(out: Path) -> Path:
    """Folder of a sweep's run files."""
    return out / RUNS_FOLDER


class InvalidRunFile(UserError):
    """A run file that cannot be read, is not JSON, or does not match the run schema.

    Args:
        path: The file.
        reason: One line: what is wrong with it.
    """

    def __init__(self, path: Path, reason: str) -> None:
        super().__init__(path, reason)
        self.path = path
        self.reason = reason

    def __str__(self) -> str:
        return f"invalid run file {self.path}: {self.reason}"


class InvalidRunFiles(UserError):
    """Some run files of the folders read are invalid (each was reported on stderr)."""


def read_run(path: Path, root: Path | None = None) -> dict[str, Any]:
    """A complete, schema-valid run file.

    Args:
        path: The run file.
        root: The results folder it was found in: a file that links outside it is not
            read (``untrusted_files``). None for a file named on the command line (its own
            folder, links resolved).

    Raises:
        InvalidRunFile: Unreadable (or missing), a link outside ``root``, no regular file,
            over ``MAX_DOCUMENT_BYTES``, truncated, not JSON, or not matching the run
            schema; the reason is one line.
    """
    try:
        document = parse_json(read_text(path, path.resolve().parent if root is None else root))
    except UntrustedFileError as error:
        raise InvalidRunFile(path, error.reason) from None
    except OSError as error:
        raise InvalidRunFile(path, error.strerror or type(error).__name__) from None
    except ValueError as error:  # JSONDecodeError, UnicodeDecodeError, parse_json's own
        raise InvalidRunFile(path, f"not valid JSON ({_short(str(error))})") from None
    try:
        validate(document, "run")
    except jsonschema.ValidationError as error:
        where = "/".join(str(part) for part in error.absolute_path) or "top level"
        raise InvalidRunFile(
            path, f"does not match the run schema at {where}: {_short(error.message)}"
        ) from None
    for where, name in (
        ("condition", document["condition"]),
        ("config/condition", document["config"]["condition"]),
    ):
        if name not in CONDITION_NAMES:
            raise InvalidRunFile(path, f"unknown condition {_short(repr(name))} at {where}")
    return document


CONDITION_NAMES = frozenset(c.name for c in CONDITIONS)


def _short(text: str, limit: int = 120) -> str:
    """One line of at most ``limit`` characters."""
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def load_run(path: Path, root: Path | None = None) -> dict[str, Any] | None:
    """A complete, schema-valid run file, or None (missing, truncated, or invalid; ``root``
    as in ``read_run``)."""
    try:
        return read_run(path, root)
    except InvalidRunFile:
        return None


def scan_runs(folders: list[Path]) -> tuple[list[dict[str, Any]], list[InvalidRunFile]]:
    """Every run file under ``FOLDER/runs/`` of each folder, sorted by file name.

    Returns:
        The valid run documents, and one ``InvalidRunFile`` per file that is not.
    """
    runs, invalid = [], []
    for folder in folders:
        for path in sorted(runs_dir(folder).glob("*.json")):
            try:
                runs.append(read_run(path, folder))
            except InvalidRunFile as error:
                invalid.append(error)
    return runs, invalid


def load_runs(
    folders: list[Path], skip_invalid: bool = True, warn: TextIO | None = None
) -> list[dict[str, Any]]:
    """All valid run files under ``FOLDER/runs/`` of each folder, sorted by file name.

    Args:
        folders: Sweep folders.
        skip_invalid: Go on without invalid files; otherwise raise once all are reported.
        warn: Where each invalid file is reported, one line naming it (None: nowhere; the
            CLI passes ``sys.stderr``).

    Raises:
        InvalidRunFiles: Some file is invalid and ``skip_invalid`` is False (where one
            file is, the error names it and nothing is written to ``warn``).
    """
    runs, invalid = scan_runs(folders)
    if len(invalid) == 1 and not skip_invalid:  # one file, one line
        raise InvalidRunFiles(
            f"{invalid[0]}; fix or remove it, or pass --skip-invalid to go on without it"
        )
    if warn is not None:
        for error in invalid:
            print(f"hfbench: {'warning' if skip_invalid else 'error'}: {error}", file=warn)
    if invalid and not skip_invalid:
        raise InvalidRunFiles(
            f"{len(invalid)} invalid run file{'s' if len(invalid) > 1 else ''} (listed above); "
            "fix or remove them, or pass --skip-invalid to go on without them"
        )
    return runs


_CREATED: list[Path] = []  # folders ensure_writable made in this process, deepest last


def ensure_writable(folder: Path) -> None:
    """Create ``folder`` if needed and check a file can be written there. The folders it
    creates are noted, so that a command refused afterwards leaves none of them behind
    (``remove_created_folders``).

    Raises:
        UserError: It cannot be created or written (a file in the way, read-only, full).
    """
    missing = [p for p in (folder, *folder.parents) if not p.exists()]
    _CREATED.extend(reversed(missing))
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".write-test-"):
            pass
    except OSError as error:
        raise UserError(f"cannot write to output folder {folder}: {error.strerror}") from None


def remove_created_folders() -> None:
    """Remove the folders ``ensure_writable`` created that are still empty, deepest first:
    a refused command (exit 2) writes nothing, not even an empty ``--out`` folder."""
    while _CREATED:
        with contextlib.suppress(OSError):  # not empty (something was written), or gone
            _CREATED.pop().rmdir()


PARTIAL_FOLDERS = (
    RUNS_FOLDER,
    "checkpoints",
    "policies",
)  # where a sweep writes through temp files


def remove_partial_files(out: Path) -> int:
    """Delete temp files left by an interrupted sweep (a worker killed while it wrote a
    checkpoint, say) in the sweep folder and its run, checkpoint and policy folders; returns
    how many there were."""
    stale = [p for folder in PARTIAL_FOLDERS for p in (out / folder).glob(f"*{TEMP_SUFFIX}")]
    stale += list(out.glob(f"*{TEMP_SUFFIX}"))
    for path in stale:
        path.unlink(missing_ok=True)
    return len(stale)
