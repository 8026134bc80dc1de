"""Nevada Geodetic Laboratory time series: ``.tenv3`` (ENU) and ``.txyz2`` (XYZ).

Both are parsed by field position (whitespace-separated fields in a fixed
order), one station per file, one record per day.

``.tenv3`` (NGL's README_tenv3): site, YYMMMDD, decimal year, MJD, GPS week,
day, reference meridian (deg), east integer + fraction (m), north integer +
fraction (m), up integer + fraction (m), antenna height, sigma E/N/U (m),
correlations EN, EU, NU, and (files since 2015) latitude, longitude (deg) and
ellipsoidal height (m). The position is taken from latitude/longitude/height
(longitudes outside [-180, 180) are wrapped), the covariance from the ENU
sigmas and correlations, rotated to ECEF.

``.txyz2``: site, YYMMMDD, decimal year, X, Y, Z (m), sigma X/Y/Z (m), three
correlations, antenna height. **Correlation order verified as XY, YZ, XZ**: on
the NGL file of AREQ (Arequipa) only this order turns the XYZ covariance into
the usual ENU one (sigma E, N, U = 0.8, 0.7, 3.2 mm with |corr| < 0.12); read as
XY, XZ, YZ it would give a N-U correlation of 0.85 and sigma N > 2 sigma E
(tests/io/test_ngl.py keeps this check).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from geodesy.covariance import cov_from_sigma_corr
from geodesy.epochs import EpochLike, parse_epoch
from geodesy.frames import ecef2enu_matrix, geodetic2ecef
from geodesy.io._common import (
    check_sigma_corr,
    checked_covariances,
    file_error,
    parse_float,
    select_record,
    split_records,
)
from geodesy.stations import StationSet

TENV3_FIELDS = (
    "site", "date", "decimal_year", "mjd", "gps_week", "day", "reflon", "e0", "east", "n0",
    "north", "u0", "up", "antenna", "sig_e", "sig_n", "sig_u", "corr_en", "corr_eu", "corr_nu",
    "latitude", "longitude", "height",
)  # fmt: skip
TXYZ2_FIELDS = (
    "site", "date", "decimal_year", "x", "y", "z", "sig_x", "sig_y", "sig_z", "corr_xy",
    "corr_yz", "corr_xz", "antenna",
)  # fmt: skip


def is_record(line: str) -> bool:
    """A data line of an NGL series: not blank, not the header of newer files, no comment."""
    parts = line.split(maxsplit=1)
    return bool(parts) and parts[0] not in ("site", "STATION") and not line.lstrip().startswith("#")


def _numbers(
    rows: list[list[str]],
    lines: list[int],
    cols: list[int],
    fields: tuple[str, ...],
    path: str | Path,
) -> np.ndarray:
    out = np.empty((len(rows), len(cols)))
    for r, (parts, line) in enumerate(zip(rows, lines, strict=True)):
        for c, col in enumerate(cols):
            out[r, c] = parse_float(parts[col], path, line, fields[col])
    return out


def _one_site(rows: list[list[str]], lines: list[int], path: str | Path) -> str:
    site = rows[0][0]
    for parts, line in zip(rows, lines, strict=True):
        if parts[0] != site:
            raise file_error(
                path, f"station {parts[0]!r} in a file of {site!r}.", line=line, field="site"
            )
    return site


def read_tenv3(
    path: str | Path, *, epoch: EpochLike | None = None, frame: str | None = None
) -> StationSet:
    """The record of an NGL ``.tenv3`` file at ``epoch`` as a one-station set.

    Raises
    ------
    StationFileError
        Too few fields (a file without latitude/longitude/height columns),
        non-numeric values, bad sigmas or correlations, no record at the epoch.
    """
    rows, lines = split_records(path, TENV3_FIELDS, len(TENV3_FIELDS), is_record)
    site = _one_site(rows, lines, path)
    values = _numbers(rows, lines, [2, *range(14, 23)], TENV3_FIELDS, path)
    k = select_record(values[:, 0], None if epoch is None else parse_epoch(epoch), path, lines)
    t, sig, corr, lat, lon, h = values[k, 0], values[k, 1:4], values[k, 4:7], *values[k, 7:10]
    check_sigma_corr(sig[None], corr[None], path, [lines[k]], TENV3_FIELDS[14:20])
    if not -90 <= lat <= 90:
        raise file_error(
            path, f"latitude {lat} outside [-90, 90].", line=lines[k], field="latitude"
        )
    lon = (lon + 180.0) % 360.0 - 180.0  # NGL prints e.g. -268.9 for 91.1 E
    xyz = geodetic2ecef(np.array([lon]), np.array([lat]), np.array([h]))
    R = ecef2enu_matrix(np.array([lon]), np.array([lat]))[0]
    cov_enu = cov_from_sigma_corr(sig[None], corr[None])[0]
    cov = checked_covariances((R.T @ cov_enu @ R)[None], (site,), path)
    return StationSet(
        ids=(site,),
        xyz=xyz,
        cov=cov,
        epochs=np.array([t]),
        frame=frame,
        source=str(path),
        notes=(f"{site}: record of {rows[k][1]} (line {lines[k]}).",),
        metadata={"format": "tenv3", "line": lines[k], "enu_covariance_m2": cov_enu},
    )


def read_txyz2(
    path: str | Path, *, epoch: EpochLike | None = None, frame: str | None = None
) -> StationSet:
    """The record of an NGL ``.txyz2`` file at ``epoch`` as a one-station set."""
    rows, lines = split_records(path, TXYZ2_FIELDS, 12, is_record)
    site = _one_site(rows, lines, path)
    values = _numbers(rows, lines, list(range(2, 12)), TXYZ2_FIELDS, path)
    k = select_record(values[:, 0], None if epoch is None else parse_epoch(epoch), path, lines)
    xyz, sig = values[k, 1:4], values[k, 4:7]
    rxy, ryz, rxz = values[k, 7:10]
    corr = np.array([rxy, rxz, ryz])
    check_sigma_corr(sig[None], np.array([[rxy, ryz, rxz]]), path, [lines[k]], TXYZ2_FIELDS[6:12])
    cov = checked_covariances(cov_from_sigma_corr(sig[None], corr[None]), (site,), path)
    return StationSet(
        ids=(site,),
        xyz=xyz[None],
        cov=cov,
        epochs=np.array([values[k, 0]]),
        frame=frame,
        source=str(path),
        notes=(f"{site}: record of {rows[k][1]} (line {lines[k]}).",),
        metadata={"format": "txyz2", "line": lines[k]},
    )


def record_epochs(path: str | Path, fmt: str) -> tuple[str, np.ndarray]:
    """Site and record epochs (decimal years) of a ``tenv3`` or ``txyz2`` file."""
    fields, minimum = (TENV3_FIELDS, len(TENV3_FIELDS)) if fmt == "tenv3" else (TXYZ2_FIELDS, 12)
    rows, lines = split_records(path, fields, minimum, is_record)
    return _one_site(rows, lines, path), _numbers(rows, lines, [2], fields, path)[:, 0]
