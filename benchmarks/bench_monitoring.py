"""Monitoring benchmark: ingest cost against series length, time series and status latency.

Run: ``.venv/bin/python benchmarks/bench_monitoring.py [--days 3650 --stations 50]``.
Starts ``python -m app`` (SQLite) on a free loopback port with a temporary data
directory, creates a network and ingests ``--days`` daily epochs of the synthetic
network (``geodesy.samples.synthetic_monitoring_epochs``) as JSON, one request each;
prints the median ingest time of epochs 2-21 against that of the same 20 epochs sent again
after the last one, at new dates (the same analysis work: the ratio says whether the cost
grows with the series), and against the same epochs ingested into a new network of the
same database (which separates the length of the series from the size of the database);
the last 20 epochs of the series cost more for another reason, their moved stations take
more detection rounds. Beside each median: the median of the same epochs' analysis in
this process (``pair_epochs(...).analyze``, the library's part of an ingest); the rest is
HTTP, JSON, validation and the database write. Then p50/p99 of ``GET .../timeseries`` of
one station over the whole series and of ``GET .../status`` (30 requests each, keep-alive).

``--postgres`` runs the server on a throwaway PostgreSQL cluster on loopback (Debian's
server binaries, as the tests start it) instead of SQLite. ``--root DIR`` runs the server
of another checkout (e.g. ``git worktree add /tmp/before REV``): the figures before and
after a change, from the same client.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path

import httpx
import numpy as np
from bench_service import ROOT, start_server  # the sibling script: python -m app on loopback

from geodesy import AnalysisOptions
from geodesy.pairing import pair_epochs
from geodesy.samples import synthetic_monitoring_epochs

ALPHA = 0.001


def timed(client: httpx.Client, path: str, count: int = 30) -> np.ndarray:
    out = []
    for _ in range(count):
        t0 = time.perf_counter()
        client.get(path).raise_for_status()
        out.append(time.perf_counter() - t0)
    return 1e3 * np.array(out)


@contextmanager
def postgres_database() -> Iterator[str]:
    """A database on a throwaway loopback cluster (the tests' helper, tests/postgres.py)."""
    sys.path.insert(0, str(ROOT / "tests"))
    from postgres import Cluster, find_bindir, fresh_database

    bindir = find_bindir()
    if bindir is None:
        raise SystemExit("--postgres: no PostgreSQL server binaries (apt-get install postgresql)")
    cluster = Cluster(bindir)
    try:
        with fresh_database(cluster.url) as url:
            yield url
    finally:
        cluster.stop()


def analysis_ms(epochs: list, reference) -> float:
    """Median time (ms) of the library's analysis of ``epochs`` against ``reference``."""
    options = AnalysisOptions(alpha=ALPHA)
    out = []
    for sset in epochs:
        t0 = time.perf_counter()
        pair_epochs(reference, sset).analyze(options)
        out.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(out))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--days", type=int, default=3650)
    parser.add_argument("--stations", type=int, default=50)
    parser.add_argument("--postgres", action="store_true", help="PostgreSQL instead of SQLite")
    parser.add_argument("--root", type=Path, default=ROOT, help="checkout whose server runs")
    opts = parser.parse_args()
    epochs = synthetic_monitoring_epochs(opts.days, opts.stations)
    with tempfile.TemporaryDirectory() as tmp, ExitStack() as stack:
        database = stack.enter_context(postgres_database()) if opts.postgres else None
        proc, url = start_server(
            Path(tmp) / "var", workers=1, database_url=database, root=opts.root.resolve()
        )
        try:
            with httpx.Client(base_url=url, timeout=120) as client:
                levels = {"warning": 10, "alarm": 20}
                network = {
                    "name": "bench",
                    "options": {"alpha": ALPHA},
                    "thresholds": {"horizontal_mm": levels, "vertical_mm": levels},
                }
                net = client.post("/v1/networks", json=network).json()["id"]

                def post(sset, epoch: float, network_id: str = net) -> float:
                    body = {
                        "stations": [
                            {"id": i, "xyz": sset.xyz[k].tolist(), "cov": sset.cov[k].tolist()}
                            for k, i in enumerate(sset.ids)
                        ],
                        "epoch": repr(epoch),
                    }
                    t0 = time.perf_counter()
                    path = f"/v1/networks/{network_id}/epochs"
                    client.post(path, json=body).raise_for_status()
                    return 1e3 * (time.perf_counter() - t0)

                ingest_ms = np.array([post(e, float(e.epochs[0])) for e in epochs])
                # the same work at the end of the series: epochs 2-21 again, at new dates
                end = 2025.0 + opts.days / 365.25
                replay_ms = np.array(
                    [post(e, end + k / 365.25) for k, e in enumerate(epochs[1:21])]
                )
                # and into a new network in the same database: series length 1 to 21
                fresh = client.post("/v1/networks", json={**network, "name": "fresh"}).json()["id"]
                fresh_ms = np.array([post(e, float(e.epochs[0]), fresh) for e in epochs[:21]])
                early, late = np.median(ingest_ms[1:21]), np.median(ingest_ms[-20:])
                replay, new = np.median(replay_ms), np.median(fresh_ms[1:])
                db = "PostgreSQL" if opts.postgres else "SQLite"
                print(
                    f"python -m app of {opts.root.resolve()}, {db}; "
                    f"{opts.stations} stations, {opts.days} daily epochs; the analysis column "
                    f"is the library of {ROOT}, in this process"
                )
                first, last = (
                    analysis_ms(epochs[1:21], epochs[0]),
                    analysis_ms(epochs[-20:], epochs[0]),
                )
                rows = [
                    ("epochs 2-21 of the series", early, first, ""),
                    (
                        f"the same 20 after epoch {opts.days}",
                        replay,
                        first,
                        f"x{replay / early:.2f} of the first",
                    ),
                    (
                        "the same 20 into a new network",
                        new,
                        first,
                        f"x{replay / new:.2f}: long series / short, same database",
                    ),
                    (
                        "the last 20 epochs",
                        late,
                        last,
                        f"x{late / early:.2f}: moved stations, more detection rounds",
                    ),
                ]
                for label, value, library, note in rows:
                    print(
                        f"ingest, {label:<34} median {value:7.1f} ms "
                        f"(analysis {library:5.1f} ms, the rest {value - library:5.1f} ms)  {note}"
                    )
                print(f"ingest, all:  {ingest_ms.sum() / 1e3:7.1f} s in total")
                series = timed(client, f"/v1/networks/{net}/timeseries?station=S03")
                status = timed(client, f"/v1/networks/{net}/status")
                n_points = len(
                    client.get(f"/v1/networks/{net}/timeseries?station=S03").json()["points"]
                )
                for label, lat in ((f"timeseries ({n_points} points)", series), ("status", status)):
                    p50, p99 = np.percentile(lat, [50, 99])
                    print(f"{label:<28} p50 {p50:7.1f} ms   p99 {p99:7.1f} ms")
        finally:
            proc.terminate()
            proc.wait(timeout=30)


if __name__ == "__main__":
    main()
