"""Reading speed of a SINEX file with full covariance, against the raw line read.

Run: ``.venv/bin/python benchmarks/bench_sinex.py [--stations 500]``. Writes a
SINEX of N stations with a dense (3N x 3N) covariance to a temporary folder,
then times ``read_stations`` on it (median of 5) beside the time to merely read
its lines (the I/O floor), and prints the ratio.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
from _timing import median_time

from geodesy.covariance import blocks_of
from geodesy.io import read_stations, write_sinex
from geodesy.stations import StationSet


def make_set(n: int, rng: np.random.Generator) -> StationSet:
    xyz = 6.371e6 * np.array([0.6, 0.3, np.sqrt(0.55)]) + rng.normal(scale=1e5, size=(n, 3))
    A = rng.normal(size=(3 * n, 3 * n))
    full = 1e-6 * (A @ A.T / (3 * n) + np.eye(3 * n))
    ids = tuple(f"S{i:03d}" for i in range(n))
    return StationSet(ids, xyz, blocks_of(full), np.full(n, 2024.5), full_cov=full)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--stations", type=int, nargs="+", default=[50, 500])
    opts = parser.parse_args()
    rng = np.random.default_rng(1)
    print(
        f"{'stations':>8} {'file [MiB]':>11} {'lines':>8} {'read lines [s]':>15} "
        f"{'read_stations [s]':>18} {'ratio':>6}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        for n in opts.stations:
            path = Path(tmp) / f"net{n}.snx"
            write_sinex(make_set(n, rng), path)
            floor = median_time(lambda p=path: p.read_text().splitlines())
            full = median_time(lambda p=path: read_stations(p))
            n_lines = len(path.read_text().splitlines())
            size = path.stat().st_size / 2**20
            row = f"{n:>8} {size:>11.1f} {n_lines:>8} {floor:>15.3f} {full:>18.3f}"
            print(f"{row} {full / floor:>6.1f}")


if __name__ == "__main__":
    main()
