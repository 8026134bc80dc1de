"""A real ``dask.distributed`` cluster on loopback, for the tests and the benchmarks."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import distributed


@contextmanager
def loopback_cluster(workers: int) -> Iterator[distributed.LocalCluster]:
    """``workers`` worker processes of one thread each on 127.0.0.1, no dashboard, quiet
    logs (errors only): what ``--scheduler`` is then given the address of."""
    with distributed.LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=40,
    ) as cluster:
        yield cluster
