"""Keep freed memory in the process: the allocator setting the estimators run fastest with.

numpy takes every array above 128 KiB from glibc's ``mmap`` and gives it back to the
system when it is freed, so each temporary of a large estimate (0.8 MB per row of
100,000 stations) is page-faulted in afresh: at 100,000 stations that is a third of
the time of ``estimate_similarity`` (``benchmarks/bench_similarity.py`` prints both).
Raising glibc's ``mmap`` and trim thresholds keeps freed blocks in the heap for the
next temporary. The price is memory that stays with the process after a large
estimate (up to the trim threshold), which a long-running service holds anyway.

The library never calls this itself: the command-line tool and the service do, at
start (a process-wide setting belongs to the program, not to an imported module).
"""

from __future__ import annotations

import ctypes
import sys

_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
MMAP_THRESHOLD_BYTES = 32 * 2**20
"""Blocks below this come from the heap (glibc's largest allowed value on 64-bit)."""
TRIM_THRESHOLD_BYTES = 256 * 2**20
"""Free memory at the top of the heap beyond this is given back to the system."""


def keep_freed_memory() -> bool:
    """Set glibc's ``mmap`` and trim thresholds (:data:`MMAP_THRESHOLD_BYTES`,
    :data:`TRIM_THRESHOLD_BYTES`) for this process. Returns whether they were set
    (False off glibc, e.g. on macOS or musl: nothing changes there)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL("libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    return bool(
        mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)
        and mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES)
    )
