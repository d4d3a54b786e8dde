"""Keep freed memory in the process's heap, so an update's temporaries reuse warm pages.

glibc serves allocations above its mmap threshold (128 KiB, rising to the largest block
freed) with fresh ``mmap`` pages and trims the heap's free top back to the system; one SAC
update of 4 pendulum agents allocates and frees a few MiB of activations and gradients
(blocks of 2 MiB at 8 stacked 256 × 256 critics), and touching fresh pages cost hundreds of
page faults per update (``getrusage`` on a 2-vCPU AMD EPYC: a median of 496.5 per update at
glibc's defaults against 1.0 with this setting, ``results/narrow_layer_timing_avx2.json``).
With a fixed mmap threshold of 32 MiB (glibc's largest) and trimming only above 1 GiB of free
heap, blocks up to 32 MiB are reused from the heap; larger ones (replay buffers) still come
from ``mmap``.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

MMAP_THRESHOLD = 32 * 1024 * 1024  # [bytes] glibc's HEAP_MAX on 64-bit: its largest allowed
TRIM_THRESHOLD = 1 << 30  # [bytes] free heap top kept before glibc returns it
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # malloc.h's mallopt parameters
_done = False


def keep_freed_memory() -> bool:
    """Set glibc's thresholds once per process (a process-wide setting, like
    ``torch.set_flush_denormal``); False where the C library is not glibc.
    """
    global _done
    if _done:
        return True
    if not sys.platform.startswith("linux"):
        return False
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # musl and other C libraries have no mallopt
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    _done = bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(
        mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD)
    )
    return _done
