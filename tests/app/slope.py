"""The simulated slope of the monitoring tests: 60 daily epochs of 12 stations, one creeping
1.5 mm/day from day 20, one jumping 30 mm at day 40 (the ``epochs`` fixture of conftest)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from geodesy.frames import ecef2enu_matrix, ecef2geodetic
from geodesy.io import write_station_csv
from geodesy.stations import StationSet

DAYS, N = 60, 12
CREEP, JUMP = "S03", "S07"
SIGMA_ENU_M = np.array([2e-3, 2e-3, 5e-3])
T0 = 2025.0
LEVELS = {
    "horizontal_mm": {"warning": 10, "alarm": 20},
    "vertical_mm": {"warning": 20, "alarm": 40},
}


def truth_enu_m(day: int) -> np.ndarray:
    """The simulated motion (n, 3) of every station in E, N, U (m)."""
    d = np.zeros((N, 3))
    d[int(CREEP[1:]), 0] = 1.5e-3 * max(0, day - 20)  # creeps east
    d[int(JUMP[1:]), 1] = 30e-3 if day >= 40 else 0.0  # jumps north
    return d


NOISE_ENU_M: list[np.ndarray] = []  # the simulated noise of every day, filled by the fixture


def slope_epochs() -> list[dict]:
    """The epochs as ``POST .../epochs`` JSON bodies (fills :data:`NOISE_ENU_M`)."""
    NOISE_ENU_M.clear()
    rng = np.random.default_rng(606)
    centre = np.array([4.2e6, 1.1e6, 4.6e6])
    xyz = centre + rng.normal(scale=2e3, size=(N, 3))
    lon, lat, _ = ecef2geodetic(xyz)
    R = ecef2enu_matrix(lon, lat)  # ECEF -> ENU
    cov = np.swapaxes(R, 1, 2) @ (SIGMA_ENU_M**2 * np.eye(3)) @ R
    out = []
    for day in range(DAYS):
        noise = rng.normal(size=(N, 3)) * SIGMA_ENU_M
        NOISE_ENU_M.append(noise)
        enu = truth_enu_m(day) + noise
        pos = xyz + np.einsum("nji,nj->ni", R, enu)
        stations = [
            {"id": f"S{k:02d}", "xyz": pos[k].tolist(), "cov": cov[k].tolist()} for k in range(N)
        ]
        out.append({"stations": stations, "epoch": f"{T0 + day / 365.25:.8f}"})
    return out


def write_station_files(epochs: list[dict], folder: Path) -> list[Path]:
    """Each epoch of ``epochs`` (as :func:`slope_epochs` gives them) as a station CSV in
    ``folder`` (made here): day000.csv, day001.csv, ..."""
    folder.mkdir()
    paths = []
    for day, e in enumerate(epochs):
        n = len(e["stations"])
        sset = StationSet(
            ids=tuple(s["id"] for s in e["stations"]),
            xyz=np.array([s["xyz"] for s in e["stations"]]),
            cov=np.array([s["cov"] for s in e["stations"]]),
            epochs=np.full(n, float(e["epoch"])),
        )
        paths.append(folder / f"day{day:03d}.csv")
        write_station_csv(sset, paths[-1])
    return paths
