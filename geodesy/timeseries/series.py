"""One station's position time series, in local East/North/Up (the one convention here).

Every reader of :mod:`geodesy.timeseries.readers` returns a :class:`TimeSeries`:
displacements ``(E, N, U)`` in metres from a reference position, with a 3x3
covariance per epoch in m^2, epochs as decimal years (:mod:`geodesy.epochs`),
sorted and unique. The reference is the file's own (the ``XYZ Reference
position`` of a ``.pos`` file) or the first record's position; displacement-only
formats (NGL ``.tenv``, JPL ``.series``, SIO ``.neu`` without header) have none.
"""

from __future__ import annotations

import csv
import datetime as dt
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from geodesy._typing import BoolArray, FloatArray
from geodesy.epochs import to_datetime
from geodesy.exceptions import InputShapeError
from geodesy.frames import ecef2enu_matrix, ecef2geodetic

ENU = ("east", "north", "up")
"""Component order of every array of a series (index 0, 1, 2)."""
SERIES_CSV_COLUMNS = (
    "station", "epoch", "east_m", "north_m", "up_m", "cov_ee_m2", "cov_en_m2", "cov_eu_m2",
    "cov_nn_m2", "cov_nu_m2", "cov_uu_m2",
)  # fmt: skip
"""Columns of :func:`write_series` (the upper triangle of the ENU covariance)."""
_UPPER = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


@dataclass(frozen=True)
class TimeSeries:
    """Daily (or any) positions of one station as ENU displacements with covariances.

    Attributes
    ----------
    station : str
    epochs : (n,) ndarray
        Decimal years, strictly increasing.
    enu_m : (n, 3) ndarray
        East, North, Up displacement from ``reference_xyz_m`` (or from the series'
        own origin when that is ``None``), m.
    cov_enu_m2 : (n, 3, 3) ndarray
        Covariance of each row of ``enu_m``, m^2 (zero correlations where the
        file gives none).
    reference_xyz_m : (3,) ndarray or None
        ECEF position the displacements are counted from, m.
    frame : str or None
        Reference frame named by the file.
    source, format : str
        File and format it was read from.
    lines : (n,) ndarray of int
        Line of each record in ``source`` (1-based), for messages.
    notes : tuple of str
        What the reader did (sorted records, units converted, missing columns).
    """

    station: str
    epochs: FloatArray
    enu_m: FloatArray
    cov_enu_m2: FloatArray
    reference_xyz_m: FloatArray | None = None
    frame: str | None = None
    source: str = ""
    format: str = ""
    lines: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        n = len(self.epochs)
        if self.enu_m.shape != (n, 3) or self.cov_enu_m2.shape != (n, 3, 3):
            raise InputShapeError(
                f"TimeSeries {self.station}: epochs ({n},), enu_m {self.enu_m.shape} and "
                f"cov_enu_m2 {self.cov_enu_m2.shape} do not match (n,), (n, 3), (n, 3, 3)."
            )
        if n and not np.all(np.diff(self.epochs) > 0):
            raise InputShapeError(f"TimeSeries {self.station}: epochs must strictly increase.")
        if len(self.lines) == 0:
            object.__setattr__(self, "lines", np.arange(1, n + 1))
        for value in (self.epochs, self.enu_m, self.cov_enu_m2, self.lines):
            value.flags.writeable = False

    def __len__(self) -> int:
        return len(self.epochs)

    @property
    def datetimes(self) -> list[dt.datetime]:
        """The epochs as datetimes (UTC)."""
        return [to_datetime(float(t)) for t in self.epochs]

    @property
    def sigma_enu_m(self) -> FloatArray:
        """Standard deviations (n, 3) of the E, N, U displacements, m."""
        return np.sqrt(np.einsum("nii->ni", self.cov_enu_m2))

    @property
    def reference_lon_lat_h(self) -> tuple[float, float, float] | None:
        """Longitude, latitude (degrees, GRS80) and height (m) of the reference position."""
        if self.reference_xyz_m is None:
            return None
        lon, lat, h = ecef2geodetic(self.reference_xyz_m[None])
        return float(lon[0]), float(lat[0]), float(h[0])

    def select(self, keep: BoolArray, note: str | None = None) -> TimeSeries:
        """The records where ``keep`` is true (e.g. outliers screened out)."""
        return TimeSeries(
            self.station,
            self.epochs[keep],
            self.enu_m[keep],
            self.cov_enu_m2[keep],
            self.reference_xyz_m,
            self.frame,
            self.source,
            self.format,
            self.lines[keep],
            self.notes + ((note,) if note else ()),
        )


def days_since_first(epochs: FloatArray) -> np.ndarray:
    """Whole days (n,) of each epoch since the first, from the calendar (365- and
    366-day years), rounded to the nearest day: the daily grid of the noise models."""
    year = np.floor(epochs)
    start = (year - 1970).astype("datetime64[Y]").astype("datetime64[D]").astype(float)
    end = (year - 1969).astype("datetime64[Y]").astype("datetime64[D]").astype(float)
    day = start + (epochs - year) * (end - start)
    return np.rint(day - day[0]).astype(int)


def enu_from_ecef(
    xyz_m: FloatArray, cov_xyz_m2: FloatArray, reference_xyz_m: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """ENU displacements (n, 3), m, and covariances (n, 3, 3), m^2, of ECEF positions,
    in the local frame of ``reference_xyz_m`` (one rotation for the whole series)."""
    lon, lat, _ = ecef2geodetic(reference_xyz_m[None])
    R = ecef2enu_matrix(lon, lat)[0]
    enu = (xyz_m - reference_xyz_m) @ R.T
    cov = np.einsum("ij,njk,lk->nil", R, cov_xyz_m2, R)
    return enu, 0.5 * (cov + cov.transpose(0, 2, 1))


def write_series(series: TimeSeries, path: str | Path) -> None:
    """Write ``series`` as the project's series CSV (:data:`SERIES_CSV_COLUMNS`).

    Header comments carry the reference position and frame, so that
    :func:`geodesy.timeseries.read_series` reads the file back bit for bit.
    """
    with Path(path).open("w", newline="") as fh:
        if series.reference_xyz_m is not None:
            x, y, z = (repr(float(v)) for v in series.reference_xyz_m)
            fh.write(f"# reference_xyz_m: {x} {y} {z}\n")
        if series.frame:
            fh.write(f"# frame: {series.frame}\n")
        out = csv.writer(fh)
        out.writerow(SERIES_CSV_COLUMNS)
        for t, e, c in zip(series.epochs, series.enu_m, series.cov_enu_m2, strict=True):
            out.writerow(
                [series.station, repr(float(t)), *(repr(float(v)) for v in e)]
                + [repr(float(c[i, j])) for i, j in _UPPER]
            )


def covariance_from_upper(upper: FloatArray) -> FloatArray:
    """(n, 3, 3) symmetric matrices from the (n, 6) upper-triangle rows of the CSV."""
    out = np.empty((len(upper), 3, 3))
    for k, (i, j) in enumerate(_UPPER):
        out[:, i, j] = out[:, j, i] = upper[:, k]
    return out
