"""The allocator setting of the CLI and the service (geodesy.allocator)."""

import sys

import numpy as np
import pytest

from geodesy.allocator import keep_freed_memory


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_keep_freed_memory_sets_the_thresholds_and_numpy_still_works() -> None:
    assert keep_freed_memory() is True
    # large temporaries come and go as before (now from the heap)
    a = np.ones((10, 2**20))
    for _ in range(3):
        a = a + 1.0
    assert float(a[0, 0]) == 4.0
