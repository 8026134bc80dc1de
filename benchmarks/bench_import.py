"""Series into a monitoring network: an import of years of daily series, then new epochs.

Run: ``.venv/bin/python benchmarks/bench_import.py [--stations 50] [--years 10]``.

The synthetic moving network (:func:`geodesy.samples.synthetic_moving_network`: each
station its own velocity, annual term, flicker + white noise, 3 % missing days) with
``--stations`` stations over ``--years`` years plus 30 days, written as one series CSV
file per station. Two networks with the ``trajectory`` reference (trained on the first
two years), in one run on fresh SQLite stores, one importing the files cut at
``--years``, the other the files cut at 2.5 years (the baseline: a short series):

* ``geodesy monitor import`` (a child process: wall time and its peak memory, VmHWM of
  ``/proc/self/status``);
* then the next 30 days, one epoch each through the service layer's ingest (what
  ``POST .../epochs`` runs): median and 90th percentile.

The ratio of the two medians says whether an epoch costs more after years of series
(it should not: flat). The ``epoch`` reference is not the baseline here: against the
first epoch every moving station moves, and the stable-point detection then excludes
them one fit at a time: that import was far slower, and was stopped unfinished after
several minutes (not measured to the end).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _timing import SELF_MEASURED

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from app.cli import _service
from geodesy.samples import synthetic_moving_network
from geodesy.timeseries import TimeSeries, write_series
from geodesy.timeseries.series import enu_from_ecef

LATER_DAYS = 30


def write_files(epochs, end: float, folder: Path) -> list[Path]:
    """One series CSV per station of the epochs up to ``end`` (decimal year)."""
    rows: dict[str, list] = {}
    for e in epochs:
        if (e.epoch or 0.0) > end:
            break
        for k, sid in enumerate(e.ids):
            rows.setdefault(sid, []).append((e.epoch, e.xyz[k], e.cov[k]))
    folder.mkdir(parents=True)
    paths = []
    for sid, r in sorted(rows.items()):
        t = np.array([x[0] for x in r])
        xyz, cov = np.array([x[1] for x in r]), np.array([x[2] for x in r])
        enu, c = enu_from_ecef(xyz, cov, xyz[0])
        paths.append(folder / f"{sid}.csv")
        write_series(TimeSeries(sid, t, enu, c, xyz[0], frame="ITRF2014"), paths[-1])
    return paths


def run(files: list[Path], later, store: Path, start: float) -> dict[str, float]:
    """Import ``files`` into a new trajectory network on ``store``, then ingest ``later``."""
    args = ["--data-dir", str(store)]
    ref = ["--reference-model", "trajectory", "--training", f"{start}/{start + 2.0}"]
    levels = ["--warning-mm", "10,30", "--alarm-mm", "15,45"]
    subprocess.run(
        [sys.executable, "-c", SELF_MEASURED, "monitor", "init", "net", *ref, *levels, *args],
        check=True,
        capture_output=True,
    )
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", SELF_MEASURED, "monitor", "import", "net", *map(str, files), *args],
        capture_output=True,
        text=True,
        check=False,
    )
    seconds = time.perf_counter() - t0
    lines = proc.stderr.strip().splitlines()
    peak = float(lines[-1].split()[0])
    summary = next(line for line in lines if "epochs:" in line)
    networks, store_ = _service(argparse.Namespace(data_dir=store, database_url=None))
    net = networks.by_name("net")
    times = []
    for k, e in enumerate(later):
        t1 = time.perf_counter()
        networks.ingest(net.id, lambda e=e, k=k: store_.add_stations(e, name=f"later-{k}").id, None)
        times.append(time.perf_counter() - t1)
    return {
        "import_s": seconds,
        "peak_mib": peak,
        "summary": summary,
        "ingest_p50_ms": 1e3 * float(np.median(times)),
        "ingest_p90_ms": 1e3 * float(np.percentile(times, 90)),
    }


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--stations", type=int, default=50)
    p.add_argument("--years", type=float, default=10.0)
    args = p.parse_args()
    net = synthetic_moving_network(years=args.years + LATER_DAYS / 365.25, stations=args.stations)
    start = net.epochs[0].epoch or 0.0
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for label, years in (("long", args.years), ("short", 2.5)):
            end = start + years
            later = [e for e in net.epochs if (e.epoch or 0.0) > end][:LATER_DAYS]
            files = write_files(net.epochs, end, Path(tmp) / f"series-{label}")
            size = sum(f.stat().st_size for f in files) / 2**20
            print(f"{label}: {len(files)} series files, {size:.0f} MiB, {years:g} years of records")
            out[label] = run(files, later, Path(tmp) / label, start)
    for label, r in out.items():
        print(
            f"{label:>6}: import {r['import_s']:.0f} s, peak {r['peak_mib']:.0f} MiB; "
            f"then one new epoch: p50 {r['ingest_p50_ms']:.0f} ms, p90 {r['ingest_p90_ms']:.0f} ms"
        )
        print(f"{'':>8}{r['summary']}")
    ratio = out["long"]["ingest_p50_ms"] / out["short"]["ingest_p50_ms"]
    print(f"ingest p50 after {args.years:g} years / after 2.5 years: x{ratio:.2f}")


if __name__ == "__main__":
    main()
