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

import datetime as dt
from contextlib import AbstractContextManager
from dataclasses import dataclass
from importlib.resources import as_file, files
from importlib.resources.abc import Traversable
from pathlib import Path

import numpy as np

from geodesy.epochs import decimal_year
from geodesy.exceptions import OptionError, SampleNotFoundError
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
    SampleNotFoundError
        No such sample (a ``FileNotFoundError``).
    """
    resource = files("geodesy").joinpath("_data", *name.split("/"))
    if not resource.is_file():
        raise SampleNotFoundError(f"no sample {name!r} in the geodesy package")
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


@dataclass(frozen=True)
class MovingNetwork:
    """A synthetic GNSS network whose stations all move (SYNTHETIC, not measured).

    Attributes
    ----------
    epochs : list of StationSet
        One per day, ECEF metres, covariances m^2 (the white noise only: the flicker
        noise is not in them, as in real daily solutions).
    velocities_enu_mm_per_yr : (n, 3) ndarray
    step_station, creep_station : str
    step_epoch, creep_start : float
        Decimal years.
    step_enu_mm : (3,) ndarray
    creep_enu_mm_per_yr : (3,) ndarray
    """

    epochs: list[StationSet]
    velocities_enu_mm_per_yr: np.ndarray
    step_station: str
    step_epoch: float
    step_enu_mm: np.ndarray
    creep_station: str
    creep_start: float
    creep_enu_mm_per_yr: np.ndarray


def synthetic_moving_network(
    years: float = 6.0, stations: int = 12, seed: int = 2026, start: float = 2020.0
) -> MovingNetwork:
    """Daily epochs of a network of moving GNSS stations (SYNTHETIC, not measured).

    ``stations`` stations 3 to 30 km apart around 38 N 23 E, from ``start``: each with
    its own velocity (-30 to +30 mm/yr per horizontal component, -5 to +5 Up), an
    annual term (1-2 mm horizontal, 3-6 mm Up, own phase), flicker noise (1.5 mm/yr^0.25
    horizontal, 4 Up) and white noise (1.5 mm horizontal, 4 mm Up). ``S04`` steps 20 mm
    East (and -12 North) at 4.5 yr; ``S09`` creeps off its trajectory at 12 mm/yr East
    from 3.5 yr. 3 % of the days are missing at random, each station its own.
    """
    from geodesy.frames import ecef2enu_matrix, geodetic2ecef
    from geodesy.timeseries.noise import NoiseSimulator

    if stations < 10:
        raise OptionError(f"synthetic_moving_network: need 10 stations or more, got {stations}")
    rng = np.random.default_rng(seed)
    n_days = round(years * 365.25)
    lon = 23.0 + rng.uniform(-0.15, 0.15, stations)
    lat = 38.0 + rng.uniform(-0.12, 0.12, stations)
    h = 300.0 + rng.uniform(-100.0, 400.0, stations)
    xyz = geodetic2ecef(lon, lat, h)
    R = ecef2enu_matrix(lon, lat)
    white = np.array([1.5e-3, 1.5e-3, 4e-3])
    cov = np.swapaxes(R, 1, 2) @ (white**2 * np.eye(3)) @ R
    velocity = np.column_stack(
        [
            rng.uniform(-30, 30, stations),
            rng.uniform(-30, 30, stations),
            rng.uniform(-5, 5, stations),
        ]
    )
    annual = np.column_stack(
        [rng.uniform(1, 2, stations), rng.uniform(1, 2, stations), rng.uniform(3, 6, stations)]
    )
    phase = rng.uniform(0, 2 * np.pi, (stations, 3))
    days = np.arange(n_days + 1)
    # one epoch at 0:00 of each calendar day (the trajectory fits take one epoch a day)
    first = dt.datetime(int(start), 1, 1) + dt.timedelta(days=round((start % 1) * 365.25))
    t = np.array([decimal_year(first + dt.timedelta(days=int(d))) for d in days])
    horizontal = NoiseSimulator.of(-1.0, 1.5e-3, 0.0, n_days).draw
    vertical = NoiseSimulator.of(-1.0, 4e-3, 0.0, n_days).draw
    enu = np.empty((n_days + 1, stations, 3))
    for k in range(stations):
        for c in range(3):
            wander = (vertical if c == 2 else horizontal)(rng, days)
            enu[:, k, c] = (
                1e-3 * velocity[k, c] * (t - start)
                + 1e-3 * annual[k, c] * np.sin(2 * np.pi * (t - start) + phase[k, c])
                + wander
                + white[c] * rng.standard_normal(n_days + 1)
            )
    step_k, creep_k = 4, 9
    step, creep = np.array([20.0, -12.0, 0.0]), np.array([12.0, 0.0, 0.0])
    step_epoch, creep_start = start + 4.5, start + 3.5
    enu[:, step_k] += 1e-3 * step * (t >= step_epoch)[:, None]
    enu[:, creep_k] += 1e-3 * np.outer(np.clip(t - creep_start, 0.0, None), creep)
    present = rng.random((n_days + 1, stations)) > 0.03
    ids = np.array([f"S{k:02d}" for k in range(stations)])
    out = []
    for d in days:
        keep = present[d]
        pos = xyz[keep] + np.einsum("nji,nj->ni", R[keep], enu[d, keep])
        out.append(
            StationSet(
                tuple(ids[keep]),
                pos,
                cov[keep],
                np.full(int(keep.sum()), t[d]),
                frame="ITRF2014",
                source="synthetic moving network",
            )
        )
    return MovingNetwork(
        out, velocity, ids[step_k], step_epoch, step, ids[creep_k], creep_start, creep
    )
