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
import tempfile
import time
from pathlib import Path

import distributed

from geodesy.cli import main as geodesy
from geodesy.io import write_station_csv
from geodesy.samples import synthetic_monitoring_epochs


def timed_batch(files: list[str], out: Path, scheduler: str | None) -> float:
    argv = ["batch", files[0], *files[1:], "-o", str(out)]
    if scheduler:
        argv += ["--scheduler", scheduler]
    t0 = time.perf_counter()
    with contextlib.redirect_stderr(io.StringIO()):
        assert geodesy(argv) == 0
    return time.perf_counter() - t0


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
            return backfill(files, folder, opts)
        results = {"in process": timed_batch(files, folder / "local.csv", None)}
        for workers in (1, 2):
            with distributed.LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                silence_logs=40,
            ) as cluster:
                out = folder / f"dask{workers}.csv"
                results[f"dask, {workers} worker(s)"] = timed_batch(
                    files, out, cluster.scheduler_address
                )
                assert out.read_bytes() == (folder / "local.csv").read_bytes()
        base = results["in process"]
        print(f"{opts.files} epoch files of {opts.stations} stations (CSV), 2-core machine")
        for label, seconds in results.items():
            print(f"{label:<20} {seconds:7.2f} s   x{base / seconds:.2f} of in process")


def backfill(files: list[str], folder: Path, opts: argparse.Namespace) -> None:
    """The ``--monitor`` runs: in process, then on clusters of 1 and 2 workers."""
    seconds, local = timed_backfill(files, folder / "local", None)
    results = {"in process": seconds}
    for workers in (1, 2):
        with distributed.LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            silence_logs=40,
        ) as cluster:
            seconds, status = timed_backfill(
                files, folder / f"dask{workers}", cluster.scheduler_address
            )
            assert status == local.replace(_network_id(local), _network_id(status))
            results[f"dask, {workers} worker(s)"] = seconds
    base = results["in process"]
    print(f"backfill of {opts.files} epochs of {opts.stations} stations (CSV, SQLite)")
    for label, seconds in results.items():
        print(f"{label:<20} {seconds:7.2f} s   x{base / seconds:.2f} of in process")


def _network_id(status_json: str) -> str:
    import json

    return str(json.loads(status_json).get("network", {}).get("id", ""))


if __name__ == "__main__":
    main()
