"""Scale-out benchmark: ``geodesy batch`` in process against a Dask cluster of 1 and 2 workers.

Run: ``.venv/bin/python benchmarks/bench_dask.py [--files 600 --stations 50]``. Writes
``--files`` daily epoch files (CSV) of a synthetic network of ``--stations`` stations
(``geodesy.samples.synthetic_monitoring_epochs``) to a temporary folder, then times
``geodesy batch REFERENCE FILES...`` (reading, pairing, one vectorised estimate per
chunk of 50 epochs) in this process and with ``--scheduler`` on a
``distributed.LocalCluster`` of 1 and of 2 worker processes (one thread each, loopback),
the cluster started before the clock runs. Checks that the three CSV files are equal.

With ``--monitor``: the same files as a monitoring network's backfill instead,
``geodesy monitor ingest NAME FILES...`` into a fresh SQLite store per run (the first
file becomes the reference; the analyses as chunks here or on the cluster, then the
writes in file order); checks that the three status documents are equal.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from geodesy.cli import main as geodesy
from geodesy.io import write_station_csv
from geodesy.samples import synthetic_monitoring_epochs

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tests.dask_cluster import loopback_cluster


def timed_batch(files: list[str], out: Path, scheduler: str | None) -> tuple[float, bytes]:
    """Seconds of ``geodesy batch`` of ``files``, and the CSV it wrote."""
    argv = ["batch", files[0], *files[1:], "-o", str(out)]
    if scheduler:
        argv += ["--scheduler", scheduler]
    t0 = time.perf_counter()
    with contextlib.redirect_stderr(io.StringIO()):
        assert geodesy(argv) == 0
    return time.perf_counter() - t0, out.read_bytes()


def timed_backfill(files: list[str], store: Path, scheduler: str | None) -> tuple[float, str]:
    """Seconds of ``geodesy monitor ingest`` of ``files`` into a new network, and its status."""
    flags = ["--data-dir", str(store)]
    with contextlib.redirect_stdout(io.StringIO()):
        assert geodesy(["monitor", "init", "bench", *flags]) == 0
    argv = ["monitor", "ingest", "bench", *files, *flags]
    if scheduler:
        argv += ["--scheduler", scheduler]
    t0 = time.perf_counter()
    with contextlib.redirect_stderr(io.StringIO()):
        assert geodesy(argv) == 0
    seconds = time.perf_counter() - t0
    status = io.StringIO()
    with contextlib.redirect_stdout(status):
        assert geodesy(["monitor", "status", "bench", "--json", *flags]) == 0
    return seconds, status.getvalue()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--files", type=int, default=600)
    parser.add_argument("--stations", type=int, default=50)
    parser.add_argument("--monitor", action="store_true", help="time a monitoring backfill")
    opts = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        files = []
        for day, sset in enumerate(synthetic_monitoring_epochs(opts.files + 1, opts.stations)):
            path = folder / f"day{day:04d}.csv"
            write_station_csv(sset, path)
            files.append(str(path))
        if opts.monitor:
            title = f"backfill of {opts.files} epochs of {opts.stations} stations (CSV, SQLite)"
            compare(title, lambda label, address: timed_backfill(files, folder / label, address))
        else:
            title = f"{opts.files} epoch files of {opts.stations} stations (CSV), 2-core machine"
            compare(
                title,
                lambda label, address: timed_batch(files, folder / f"{label}.csv", address),
            )


def compare(title: str, run: Callable[[str, str | None], tuple[float, object]]) -> None:
    """``run(label, scheduler)`` in process, then on ``LocalCluster``s of 1 and 2 workers;
    checks that every run gives the in-process output and prints the times."""
    seconds, expected = run("local", None)
    results = {"in process": seconds}
    for workers in (1, 2):
        with loopback_cluster(workers) as cluster:
            seconds, output = run(f"dask{workers}", cluster.scheduler_address)
        assert output == expected
        results[f"dask, {workers} worker(s)"] = seconds
    base = results["in process"]
    print(title)
    for label, seconds in results.items():
        print(f"{label:<20} {seconds:7.2f} s   x{base / seconds:.2f} of in process")


if __name__ == "__main__":
    main()
