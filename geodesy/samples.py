"""The sample data shipped inside the package.

The files are those of ``data/`` in a checkout (``geodesy/_data`` is a link to it,
which the wheel build turns into copies; ``data/README.md`` gives their sources),
so ``geodesy demo`` and the service's ``GEODESY_LOAD_SAMPLES`` work from an
installed package in any directory.

Examples
--------
>>> from geodesy.io import read_stations
>>> with sample_path("istanbul_1997-10.csv") as path:
...     len(read_stations(path))
5
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from importlib.resources import as_file, files
from importlib.resources.abc import Traversable
from pathlib import Path

import numpy as np

from geodesy.stations import StationSet

SAMPLE_DATASETS = (
    "istanbul_1997-10.csv",
    "istanbul_1998-03.csv",
    "sinex/istanbul_1997-10.snx",
    "sinex/istanbul_1998-03.snx",
    "sinex/auspos_str1_excerpt.snx",
    "sinex/BKG08457.SNX",
    "sinex/COE08827.SNX",
)
"""The samples the service loads as datasets (``GEODESY_LOAD_SAMPLES=1``), by relative path."""


def sample(name: str) -> Traversable:
    """The packaged sample ``name`` (a path relative to ``data/``, e.g. ``"sinex/x.snx"``).

    Raises
    ------
    FileNotFoundError
        No such sample.
    """
    resource = files("geodesy").joinpath("_data", *name.split("/"))
    if not resource.is_file():
        raise FileNotFoundError(f"no sample {name!r} in the geodesy package")
    return resource


def sample_path(name: str) -> AbstractContextManager[Path]:
    """A context manager giving a file-system path of the sample ``name``."""
    return as_file(sample(name))


SYNTHETIC_NETWORK = "synthetic slope (sample)"
"""Name of the synthetic monitoring network the service loads with the samples."""


def synthetic_monitoring_epochs(
    days: int = 300, stations: int = 12, seed: int = 2026
) -> list[StationSet]:
    """Daily epochs of a synthetic slope-monitoring network (SYNTHETIC, not measured).

    ``stations`` GNSS stations 2 km apart around 46.5 N 8 E; per day: white noise of
    2 mm horizontal and 5 mm vertical, an annual term common to all stations (3 mm
    vertical, 1 mm north), station ``S03`` creeping 0.5 mm/day down-slope (east) from
    day 100, and ``S07`` stepping 25 mm north at day 200. The covariances given are the
    white-noise ones (the common annual term is absorbed by the similarity). Epochs
    start at 2025.0.

    Returns
    -------
    list of StationSet
        One per day, ECEF metres, covariances m^2, the epoch in ``epochs``.
    """
    from geodesy.frames import ecef2enu_matrix, geodetic2ecef

    rng = np.random.default_rng(seed)
    lon = 8.0 + rng.uniform(-0.02, 0.02, stations)
    lat = 46.5 + rng.uniform(-0.015, 0.015, stations)
    h = 1500.0 + rng.uniform(-200.0, 200.0, stations)
    xyz = geodetic2ecef(lon, lat, h)
    R = ecef2enu_matrix(lon, lat)  # ECEF -> ENU per station
    sigma = np.array([2e-3, 2e-3, 5e-3])
    cov = np.swapaxes(R, 1, 2) @ (sigma**2 * np.eye(3)) @ R
    ids = tuple(f"S{k:02d}" for k in range(stations))
    out = []
    for day in range(days):
        season = np.array([0.0, 1e-3, 3e-3]) * np.sin(2 * np.pi * day / 365.25)
        enu = season + rng.normal(size=(stations, 3)) * sigma
        if stations > 3:
            enu[3, 0] += 0.5e-3 * max(0, day - 100)
        if stations > 7:
            enu[7, 1] += 25e-3 if day >= 200 else 0.0
        pos = xyz + np.einsum("nji,nj->ni", R, enu)
        epoch = 2025.0 + day / 365.25
        out.append(
            StationSet(
                ids, pos, cov, np.full(stations, epoch), frame="ITRF2014", source="synthetic"
            )
        )
    return out
