"""pybullet, imported without the build-time banner it prints on stdout.

The banner would corrupt machine-readable output (``--json``) of any command that renders.
"""

from __future__ import annotations

import ctypes
import os
from types import ModuleType


def _import_quietly() -> ModuleType:
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            import pybullet

            # The banner sits in C stdout buffer until flushed.
            ctypes.CDLL("libc.so.6").fflush(None)
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    return pybullet


pybullet = _import_quietly()
