"""Timing helpers shared by the benchmark scripts."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np


def median_time(fn: Callable[[], object], repeats: int = 5) -> float:
    """Median wall time of ``fn()`` over ``repeats`` calls after one warm-up call (seconds)."""
    fn()  # warm-up: imports, caches, page faults
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


# A ``geodesy`` command that measures its own peak (``python -c SELF_MEASURED ARGS``; the
# last line of its stderr is "N MiB"): VmHWM of /proc/self/status belongs to the process's
# memory since its exec, while ru_maxrss keeps the high-water mark of the (large) parent
# it was forked from. Linux only, like the project's machine.
SELF_MEASURED = """
import sys
from geodesy.cli import main
try:
    code = main(sys.argv[1:])
finally:
    status = open("/proc/self/status").read().split("VmHWM:")[1].split()[0]
    print(f"{int(status) / 1024:.0f} MiB", file=sys.stderr)
sys.exit(code)
"""
