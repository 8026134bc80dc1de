"""Readers of one-station position time series; :func:`read_series` picks the format.

Each layout below was taken from real files (``data/timeseries/``, sources in
``data/README.md``) and the formats' documentation; fields are read by position:

``tenv3`` (NGL)
    site, YYMMMDD, decimal year, MJD, GPS week, day, reflon, e0, east, n0, north, u0,
    up, antenna, sig_e, sig_n, sig_u, corr_en, corr_eu, corr_nu, lat, lon, h (m, deg).
    E/N/U are integer + fraction parts; positions from the first record's lat/lon/h.
``tenv`` (NGL)
    site, YYMMMDD, decimal year, MJD, GPS week, day, dE, dN, dU, antenna, sig_e,
    sig_n, sig_u, corr_en, corr_eu, corr_nu (m): displacements only.
``txyz2`` (NGL)
    site, YYMMMDD, decimal year, X, Y, Z, sig_x, sig_y, sig_z, corr XY, YZ, XZ (order
    verified in :mod:`geodesy.io.ngl`), antenna (m).
``pos`` (PBO/EarthScope 1.x)
    YYYYMMDD, HHMMSS, MJD, X..Ryz, NLat, Elong, Height, dN, dE, dU, Sn, Se, Su, Rne,
    Rnu, Reu, Soln; the header's XYZ reference position and frame. The dN/dE/dU
    columns and their covariance are taken as they are.
``gage`` (GAGE/UNAVCO/PBO position CSV, format 1.x)
    ``key, value`` header lines (``4-character ID``, ``Reference Frame``, ``Reference
    position, LAT North Latitude, LON East Longitude, H meters elevation``), then
    ``Date, North (mm), East (mm), Vertical (mm), North Std. Deviation (mm), ...,
    Quality,``: columns found by name, units (mm or m) from the name. No correlations
    in the format (E/N/U uncorrelated). Files cut down to fewer columns are read and
    say so in their notes: without standard deviations 1 mm is assumed (1 m for up),
    without Vertical the up component is 0 with a 1 m sigma.
``neu`` (SIO)
    decimal year, year, day of year, N, E, U, sig_n, sig_e, sig_u (m), ``#`` comment
    header (a PBO-style header gives the reference position and frame). Records need
    not be in order (the USUD file is not): they are sorted and that is noted.
``series`` (JPL)
    decimal year, E, N, U, sig_e, sig_n, sig_u, corr_en, corr_eu, corr_nu (m), seconds
    past J2000, year, month, day, hour, minute, second.
``xyz`` (SIO raw)
    site, ISO date-time, X, Y, Z, sig_x, sig_y, sig_z, corr XY, XZ, YZ (m). The order
    XY, XZ, YZ is the one that gives YELL (Yellowknife) the usual ENU covariance
    (sigma E, N, U = 3.5, 3.2, 10.1 mm, |corr| <= 0.28); read as XY, YZ, XZ the E-N
    correlation would be -0.59 (tests/timeseries/test_readers.py keeps this check).
``csv``
    the project's series CSV (:func:`geodesy.timeseries.write_series`).

Daily solutions without a time of day (YYMMMDD, year + day of year, MJD) are
placed at 12:00 UTC, the middle of the day they average.
"""

from __future__ import annotations

import re
from pathlib import Path

from geodesy.exceptions import StationFileError
from geodesy.io._common import read_text_lines
from geodesy.timeseries.formats import _POS_RECORD, _READERS
from geodesy.timeseries.series import (
    SERIES_CSV_COLUMNS,
    TimeSeries,
)

SERIES_FORMATS = ("tenv3", "tenv", "txyz2", "pos", "gage", "neu", "series", "xyz", "csv")
"""Formats :func:`read_series` reads."""


def detect_series_format(path: str | Path) -> str:
    """The format of a series file from its content (the first records), not its name.

    Raises
    ------
    StationFileError
        The content matches none of :data:`SERIES_FORMATS`.
    """
    text = read_text_lines(path)[:200]
    pbo = any(ln.lstrip("#").startswith("PBO Station Position Time Series") for ln in text[:2])
    if any(ln.lower().startswith("date, north") for ln in text[:40]):
        return "gage"
    if pbo and any(_POS_RECORD.match(ln) for ln in text):
        return "pos"
    if any(ln.startswith(",".join(SERIES_CSV_COLUMNS[:3])) for ln in text[:4]):
        return "csv"  # the header, after at most the reference and frame comments
    data = [ln.split() for ln in text if ln.strip() and not ln.lstrip().startswith(("#", "site"))]
    if not data:
        raise StationFileError(f"{path}: no data records.")
    parts = data[0]
    site_date = len(parts) > 1 and re.fullmatch(r"\d\d[A-Z]{3}\d\d", parts[1]) is not None
    if site_date and len(parts) >= 23:
        return "tenv3"
    if site_date and len(parts) == 16:
        return "tenv"
    if site_date and len(parts) in (12, 13):
        return "txyz2"
    if len(parts) >= 2 and re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d", parts[1]):
        return "xyz"
    if len(parts) == 9 and _all_numbers(parts):
        return "neu"
    if len(parts) == 17 and _all_numbers(parts):
        return "series"
    raise StationFileError(
        f"{path}: line 1: the series format is not recognised (expected one of "
        f"{SERIES_FORMATS}); give the format (--format)."
    )


def _all_numbers(parts: list[str]) -> bool:
    try:
        [float(p) for p in parts]
    except ValueError:
        return False
    return True


def read_series(path: str | Path, format: str | None = None) -> TimeSeries:
    """Read a one-station position time series (every format of :data:`SERIES_FORMATS`).

    Parameters
    ----------
    path : path
    format : str, optional
        One of :data:`SERIES_FORMATS`; detected from the content when not given.

    Returns
    -------
    TimeSeries
        ENU displacements (n, 3) m with covariances (n, 3, 3) m^2, sorted epochs.

    Raises
    ------
    StationFileError
        Unknown format, too few fields, a non-numeric field, a bad date, a negative
        sigma or a correlation outside [-1, 1], two records of one epoch, another
        station's record; the message names file, line and field. Nothing partial is
        returned.

    See Also
    --------
    geodesy.timeseries.fit_trajectory
        The trajectory model of a series.
    geodesy.read_stations
        One epoch of many stations.
    """
    fmt = format or detect_series_format(path)
    if fmt not in _READERS:
        raise StationFileError(
            f"{path}: unknown series format {fmt!r}; expected one of {SERIES_FORMATS}."
        )
    return _READERS[fmt](path)


__all__ = ["SERIES_FORMATS", "detect_series_format", "read_series"]
