"""Files that appear complete or not at all.

Each is written to a temp file beside its target (``<name>.<random>.partial``), flushed to
the disk, then renamed into place; on any error, Ctrl-C included, the temp file is removed.
A sweep deletes the ``*.partial`` files a killed process leaves (``runfile``).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

TEMP_SUFFIX = ".partial"


def default_file_mode() -> int:
    """Permission bits of a new file under the process's umask (``mkstemp`` makes 0600)."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


@contextmanager
def atomic_path(path: Path, suffix: str = "") -> Iterator[Path]:
    """A temp file name beside ``path`` for a writer that takes a name (pyarrow, netconvert).

    Renamed to ``path`` (with a new file's permissions) when the block ends without error;
    removed otherwise.

    Args:
        path: The target file; its folder is created.
        suffix: Appended to the temp name after ``.partial`` (for writers that read the
            format from the extension).
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, temp = tempfile.mkstemp(
        dir=path.parent, prefix=path.name + ".", suffix=TEMP_SUFFIX + suffix
    )
    os.close(fd)
    try:
        yield Path(temp)
        os.chmod(temp, default_file_mode())
        os.replace(temp, path)
    except BaseException:
        Path(temp).unlink(missing_ok=True)
        raise


@contextmanager
def atomic_open(path: Path, mode: str = "wb") -> Iterator[IO[Any]]:
    """An open temp file beside ``path``; flushed, synced and renamed to ``path`` when the
    block ends without error, removed otherwise.

    Args:
        path: The target file; its folder is created.
        mode: ``"wb"`` (bytes) or ``"w"`` (text).
    """
    with atomic_path(path) as temp, open(temp, mode) as f:
        yield f
        f.flush()
        os.fsync(f.fileno())
