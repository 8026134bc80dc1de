"""A station velocity CSV of the Cascadia network, for the ``velocities`` reference model.

Run: ``.venv/bin/python experiments/cascadia_velocities.py [OUT]`` (default
``data/networks/cascadia_velocities.csv``, the file kept in the repository).

From each of the twelve series of ``data/networks/cascadia/`` over the training years
2011-2012 (the window of ``experiments/real_network.py``): the MIDAS velocity and its
sigma (:func:`geodesy.timeseries.midas_velocity`, an estimator independent of the
trajectory fit the ``trajectory`` model makes), and the position of the median epoch of
the window, taken as the median of the window's positions (robust to the outliers a
window holds) with the median daily covariance (a day's uncertainty, not the formal
one of a mean: that is what the position of one epoch carries).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from geodesy.frames import ecef2enu_matrix, ecef2geodetic
from geodesy.io.csv import CSV_COLUMNS, VELOCITY_COLUMNS
from geodesy.monitoring import TrainingWindow
from geodesy.timeseries import midas_velocity, read_series

ROOT = Path(__file__).resolve().parents[1]
FILES = sorted((ROOT / "data/networks/cascadia").glob("*.csv"))
WINDOW = TrainingWindow.parse("2011-01-01/2012-12-31")
UPPER = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


def row(path: Path) -> list[str]:
    full = read_series(path)
    series = full.select((full.epochs >= WINDOW.start) & (full.epochs <= WINDOW.end))
    midas = midas_velocity(series)
    k = len(series) // 2  # the median epoch
    enu = np.median(series.enu_m, axis=0)
    origin = series.reference_xyz_m
    lon, lat, _ = ecef2geodetic(origin[None])
    R = ecef2enu_matrix(lon, lat)[0]  # ECEF -> ENU
    xyz = origin + R.T @ enu
    cov = R.T @ np.median(series.cov_enu_m2, axis=0) @ R
    return [
        series.station,
        *(f"{v:.4f}" for v in xyz),
        *(f"{cov[i, j]:.3e}" for i, j in UPPER),
        f"{series.epochs[k]:.4f}",
        *(f"{v:.2f}" for v in midas.velocity_mm_per_yr),
        *(f"{v:.2f}" for v in midas.velocity_sigma_mm_per_yr),
    ]


def main(out: Path) -> None:
    lines = [
        "# station velocity CSV: MIDAS velocities (E, N, U, mm/yr) of 2011-2012 and the "
        "median position of the window, NAM08",
        "# made by experiments/cascadia_velocities.py from data/networks/cascadia/",
        ",".join([*CSV_COLUMNS, "epoch", *VELOCITY_COLUMNS]),
        *(",".join(row(p)) for p in FILES),
    ]
    out.write_text("\n".join(lines) + "\n")
    print(f"wrote {out} ({len(FILES)} stations)")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "data/networks/cascadia_velocities.csv")
