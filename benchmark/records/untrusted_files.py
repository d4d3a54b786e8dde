"""Opening the files hfbench finds inside a results folder, which are not trusted.

A results folder may come from someone else (``SECURITY.md``). hfbench reads a file it
finds there, rather than one named on the command line, only when it is a regular file
inside the folder once symbolic links are resolved, and, where a size is stated, no larger
than that: a link to ``~/.ssh/id_rsa`` or ``/etc/passwd`` is not read, a named pipe does not
block the command, and a link to ``/dev/zero`` does not fill the memory.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from hfbench.scenarios.common.errors import UserError

MAX_DOCUMENT_BYTES = 64 * 2**20  # a JSON document of a results folder; run files are < 1 MiB
MAX_POLICY_BYTES = 256 * 2**20  # a saved policy zip; the suite's are < 2 MiB


class UntrustedFileError(UserError):
    """A file found in a results folder that hfbench does not read.

    Args:
        path: The file as found.
        reason: One line: why it is not read.
    """

    def __init__(self, path: Path, reason: str) -> None:
        super().__init__(path, reason)
        self.path = path
        self.reason = reason

    def __str__(self) -> str:
        return f"{self.path}: {self.reason}"


def _inside(path: Path, root: Path) -> Path:
    """``path`` with its links resolved, if that lies inside ``root`` (links resolved)."""
    target = path.resolve()
    if not target.is_relative_to(root.resolve()):
        raise UntrustedFileError(path, f"links outside the folder {root} (to {target}); not read")
    return target


def checked_file(path: Path, root: Path) -> Path:
    """``path``, once it is known to name a regular file inside ``root``.

    For readers that open the file themselves (``torch.load``, ``np.load``).

    Args:
        path: A file found inside ``root``.
        root: The results folder it was found in.

    Raises:
        UntrustedFileError: It links outside ``root``, or is no regular file (a folder, a
            named pipe, a device).
        FileNotFoundError: It does not exist (a dangling link included).
    """
    target = _inside(path, root)
    mode = target.stat().st_mode
    if not stat.S_ISREG(mode):
        raise UntrustedFileError(path, "not a regular file; not read")
    return path


def read_bytes(path: Path, root: Path, max_bytes: int) -> bytes:
    """The bytes of a regular file inside ``root``, if it holds at most ``max_bytes``.

    Args:
        path: A file found inside ``root``.
        root: The results folder it was found in.
        max_bytes: The largest file read [bytes], >= 0.

    Raises:
        UntrustedFileError: It links outside ``root``, is no regular file, or is larger
            than ``max_bytes``.
        OSError: It cannot be opened or read (FileNotFoundError where it is missing).
    """
    _inside(path, root)
    # O_NONBLOCK: a named pipe opens at once (and is then refused) instead of waiting.
    descriptor = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    with os.fdopen(descriptor, "rb") as f:
        info = os.fstat(f.fileno())
        if not stat.S_ISREG(info.st_mode):
            raise UntrustedFileError(path, "not a regular file; not read")
        if info.st_size > max_bytes:
            raise UntrustedFileError(
                path, f"{info.st_size} bytes, more than the {max_bytes} read; not read"
            )
        data = f.read(max_bytes + 1)
    if len(data) > max_bytes:  # it grew while being read
        raise UntrustedFileError(path, f"more than the {max_bytes} bytes read; not read")
    return data


def read_text(path: Path, root: Path, max_bytes: int | None = None) -> str:
    """The UTF-8 text of a regular file inside ``root`` of at most ``max_bytes`` (None:
    ``MAX_DOCUMENT_BYTES``).

    Raises:
        UntrustedFileError: As ``read_bytes``.
        OSError: As ``read_bytes``.
        UnicodeDecodeError: It is not UTF-8 (a ``ValueError``, as a JSON parse error is).
    """
    limit = MAX_DOCUMENT_BYTES if max_bytes is None else max_bytes
    return read_bytes(path, root, limit).decode("utf-8")
