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
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from geodesy._typing import FloatArray
from geodesy.covariance import cov_from_sigma_corr
from geodesy.exceptions import StationFileError
from geodesy.frames import geodetic2ecef
from geodesy.io._common import file_error, parse_float, read_text_lines, split_records
from geodesy.io.ngl import TENV3_FIELDS, TXYZ2_FIELDS
from geodesy.io.ngl import is_record as ngl_record
from geodesy.io.pbo import POS_FIELDS
from geodesy.timeseries.series import (
    SERIES_CSV_COLUMNS,
    TimeSeries,
    covariance_from_upper,
    enu_from_ecef,
)

SERIES_FORMATS = ("tenv3", "tenv", "txyz2", "pos", "gage", "neu", "series", "xyz", "csv")
"""Formats :func:`read_series` reads."""
_MJD0 = np.datetime64("1858-11-17T00:00:00", "s")


@dataclass(frozen=True)
class _Table:
    """The data records of a file as text fields, with their line numbers."""

    path: str
    fields: tuple[str, ...]
    cells: np.ndarray  # (n, k) str
    lines: np.ndarray  # (n,) int, 1-based

    def numbers(self, cols: list[int]) -> FloatArray:
        """Columns ``cols`` as floats; a bad cell is named by line and field."""
        try:
            return self.cells[:, cols].astype(float)
        except ValueError:
            out = np.empty((len(self.cells), len(cols)))
            for r, row in enumerate(self.cells):
                for c, col in enumerate(cols):
                    out[r, c] = parse_float(
                        row[col], self.path, int(self.lines[r]), self.fields[col]
                    )
            return out  # every cell a number after all (e.g. Fortran "1.0D-03")


def _table(
    path: str | Path,
    fields: tuple[str, ...],
    min_fields: int,
    is_record: Callable[[str], bool],
    lines_text: list[str] | None = None,
) -> _Table:
    rows, numbers = split_records(path, fields, min_fields, is_record, lines_text)
    rows = [parts[: len(fields)] + [""] * (len(fields) - len(parts)) for parts in rows]
    return _Table(str(path), fields, np.array(rows, dtype=str), np.array(numbers))


def _one_site(table: _Table, col: int = 0) -> str:
    site = table.cells[0, col]
    bad = np.flatnonzero(table.cells[:, col] != site)
    if bad.size:
        raise file_error(
            table.path,
            f"station {str(table.cells[bad[0], col])!r} in a file of {str(site)!r}.",
            line=int(table.lines[bad[0]]),
            field=table.fields[col],
        )
    return str(site)


def _decimal_years(when: np.ndarray) -> FloatArray:
    """Decimal years of datetime64 values (vectorised :func:`geodesy.epochs.decimal_year`)."""
    when = when.astype("datetime64[s]")
    start = when.astype("datetime64[Y]")
    year = start.astype(int) + 1970
    length = (start + np.timedelta64(1, "Y")).astype("datetime64[s]") - start.astype(
        "datetime64[s]"
    )
    return year + (when - start.astype("datetime64[s]")) / length


def _noon(days: np.ndarray) -> np.ndarray:
    return days.astype("datetime64[D]").astype("datetime64[s]") + np.timedelta64(12, "h")


def _dates(table: _Table, col: int, fmt: str, text: np.ndarray | None = None) -> np.ndarray:
    """Dates of column ``col`` (or of ``text``, one string per record, named after that
    column) in ``fmt``; a bad one is named by line and field."""
    values = table.cells[:, col] if text is None else text
    parsed = pd.to_datetime(pd.Series(values), format=fmt, errors="coerce")
    bad = np.flatnonzero(parsed.isna().to_numpy())
    if bad.size:
        raise file_error(
            table.path,
            f"not a date: {str(values[bad[0]])!r}.",
            line=int(table.lines[bad[0]]),
            field=table.fields[col],
        )
    return parsed.to_numpy().astype("datetime64[s]")


def _covariance(
    table: _Table,
    sig: FloatArray,
    corr: FloatArray,
    names: tuple[str, ...],
    notes: list[str] | None = None,
) -> FloatArray:
    """(n, 3, 3) from sigmas (n, 3) and correlations (n, 3) ordered (r01, r02, r12).

    With ``notes`` (a format whose real files carry impossible correlations), a
    record's correlations outside [-1, 1] are replaced by zero and that is noted;
    without, they are an error.
    """
    if notes is not None:
        bad = ~np.all(np.abs(corr) <= 1, axis=1)
        if bad.any():
            first = int(table.lines[np.argmax(bad)])
            notes.append(
                f"{int(bad.sum())} records have correlations outside [-1, 1] (first at line "
                f"{first}); their correlations are taken as zero."
            )
            corr = np.where(bad[:, None], 0.0, corr)
    for k in range(3):
        bad = np.flatnonzero(~(sig[:, k] >= 0))
        if bad.size:
            raise file_error(
                table.path,
                f"negative standard deviation {sig[bad[0], k]}.",
                line=int(table.lines[bad[0]]),
                field=names[k],
            )
        bad = np.flatnonzero(~(np.abs(corr[:, k]) <= 1))
        if bad.size:
            raise file_error(
                table.path,
                f"correlation {corr[bad[0], k]} outside [-1, 1].",
                line=int(table.lines[bad[0]]),
                field=names[3 + k],
            )
    cov = cov_from_sigma_corr(sig, corr)
    return 0.5 * (cov + cov.transpose(0, 2, 1))  # exactly symmetric (the CSV keeps one triangle)


def _series(
    table: _Table,
    station: str,
    fmt: str,
    when: np.ndarray,
    enu: FloatArray,
    cov: FloatArray,
    reference: FloatArray | None = None,
    frame: str | None = None,
    notes: tuple[str, ...] = (),
) -> TimeSeries:
    """Sorted by epoch (noted), duplicates rejected naming both lines."""
    epochs = _decimal_years(when)
    order = np.argsort(epochs, kind="stable")
    if np.any(order != np.arange(len(order))):
        notes = (*notes, f"{station}: records were not in time order; sorted.")
    epochs, lines = epochs[order], table.lines[order]
    dup = np.flatnonzero(np.diff(epochs) <= 0)
    if dup.size:
        a, b = lines[dup[0]], lines[dup[0] + 1]
        raise file_error(
            table.path, f"two records of the same epoch (lines {a} and {b}).", line=int(b)
        )
    return TimeSeries(
        station,
        epochs,
        enu[order],
        cov[order],
        reference,
        frame,
        table.path,
        fmt,
        lines,
        notes,
    )


TENV3, TXYZ2, POS = TENV3_FIELDS, TXYZ2_FIELDS, POS_FIELDS
TENV = (
    "site", "date", "decimal_year", "mjd", "gps_week", "day", "east", "north", "up", "antenna",
    "sig_e", "sig_n", "sig_u", "corr_en", "corr_eu", "corr_nu",
)  # fmt: skip
NEU = ("decimal_year", "year", "doy", "north", "east", "up", "sig_n", "sig_e", "sig_u")
SERIES = (
    "decimal_year", "east", "north", "up", "sig_e", "sig_n", "sig_u", "corr_en", "corr_eu",
    "corr_nu", "seconds_j2000", "year", "month", "day", "hour", "minute", "second",
)  # fmt: skip
XYZ = (
    "site",
    "datetime",
    "x",
    "y",
    "z",
    "sig_x",
    "sig_y",
    "sig_z",
    "corr_xy",
    "corr_xz",
    "corr_yz",
)


def _mjd_noon(table: _Table, col: int) -> np.ndarray:
    mjd = table.numbers([col])[:, 0]
    return _noon(_MJD0 + (np.floor(mjd) * 86400).astype("timedelta64[s]"))


def _read_tenv3(path: str | Path) -> TimeSeries:
    t = _table(path, TENV3, len(TENV3), ngl_record)
    site = _one_site(t)
    v = t.numbers([7, 8, 9, 10, 11, 12, *range(14, 23)])
    enu = np.column_stack([v[:, 0] + v[:, 1], v[:, 2] + v[:, 3], v[:, 4] + v[:, 5]])
    lat, lon, h = v[0, 12], (v[0, 13] + 180.0) % 360.0 - 180.0, v[0, 14]
    reference = geodetic2ecef(np.array([lon]), np.array([lat]), np.array([h]))[0]
    cov = _covariance(t, v[:, 6:9], v[:, 9:12], TENV3[14:20])
    note = f"{site}: E/N/U from NGL's integer + fraction parts, counted from the first record."
    return _series(t, site, "tenv3", _mjd_noon(t, 3), enu - enu[0], cov, reference, notes=(note,))


def _read_tenv(path: str | Path) -> TimeSeries:
    t = _table(path, TENV, len(TENV), ngl_record)
    site = _one_site(t)
    v = t.numbers(list(range(6, 9)) + list(range(10, 16)))
    cov = _covariance(t, v[:, 3:6], v[:, 6:9], TENV[10:16])
    note = f"{site}: displacements only (.tenv gives no position)."
    return _series(t, site, "tenv", _mjd_noon(t, 3), v[:, :3], cov, notes=(note,))


def _from_xyz(
    t: _Table, site: str, fmt: str, when: np.ndarray, v: FloatArray, order: tuple[int, int, int]
) -> TimeSeries:
    """ECEF records ``v`` = X, Y, Z, sx, sy, sz and three correlations in the file's
    ``order`` of (r_xy, r_xz, r_yz)."""
    corr = v[:, [6 + order.index(k) for k in range(3)]]
    names = t.fields[5:8] + tuple(t.fields[8 + order.index(k)] for k in range(3))
    cov_xyz = _covariance(t, v[:, 3:6], corr, names)
    enu, cov = enu_from_ecef(v[:, :3], cov_xyz, v[0, :3])
    note = f"{site}: ECEF rotated to E/N/U at the first record's position."
    return _series(t, site, fmt, when, enu, cov, v[0, :3].copy(), notes=(note,))


def _read_txyz2(path: str | Path) -> TimeSeries:
    t = _table(path, TXYZ2, 12, ngl_record)
    site = _one_site(t)
    when = _noon(_dates(t, 1, "%y%b%d"))
    return _from_xyz(t, site, "txyz2", when, t.numbers(list(range(3, 12))), (0, 2, 1))


def _read_xyz(path: str | Path) -> TimeSeries:
    t = _table(path, XYZ, len(XYZ), ngl_record)
    site = _one_site(t)
    when = _dates(t, 1, "%Y-%m-%dT%H:%M:%S")
    return _from_xyz(t, site, "xyz", when, t.numbers(list(range(2, 11))), (0, 1, 2))


_POS_RECORD = re.compile(r"^\s*\d{8}\s+\d{6}\s")
_REFERENCE = re.compile(r"XYZ Reference position\s*:\s*(\S+)\s+(\S+)\s+(\S+)(?:\s*\(([^)]*)\))?")


def _header(
    lines_text: list[str], path: str | Path
) -> tuple[FloatArray | None, str | None, str | None]:
    """Reference position, frame and station of a PBO-style header (also behind ``#``)."""
    reference, frame, site = None, None, None
    for number, raw in enumerate(lines_text[:80], start=1):
        line = raw.lstrip("#").strip()
        if m := _REFERENCE.match(line):
            reference = np.array(
                [parse_float(m.group(k), path, number, "XYZ Reference position") for k in (1, 2, 3)]
            )
            frame = frame or (m.group(4) or None)
        elif "Reference Frame" in line and ":" in line:
            frame = line.rsplit(":", 1)[1].strip() or None
        elif line.startswith("4-character ID"):
            site = line.partition(":")[2].strip() or None
    if frame is not None and frame.lower() == "unknown":
        frame = None
    return reference, frame, site


def _read_pos(path: str | Path) -> TimeSeries:
    text = read_text_lines(path)
    reference, frame, site = _header(text, path)
    if site is None:
        raise file_error(path, "no '4-character ID' header line: not a PBO .pos file?")
    t = _table(path, POS, 24, lambda ln: bool(_POS_RECORD.match(ln)), text)
    when = _dates(
        t, 0, "%Y%m%d %H%M%S", np.char.add(np.char.add(t.cells[:, 0], " "), t.cells[:, 1])
    )
    v = t.numbers(list(range(15, 24)))  # dN dE dU Sn Se Su Rne Rnu Reu
    enu = v[:, [1, 0, 2]]
    cov = _covariance(t, v[:, [4, 3, 5]], v[:, [6, 8, 7]], ("Se", "Sn", "Su", "Rne", "Reu", "Rnu"))
    return _series(t, site, "pos", when, enu, cov, reference, frame)


_GAGE_COLUMN = re.compile(r"^(north|east|vertical)( std\. deviation)? \((mm|m)\)$")
_GAGE_POSITION = re.compile(
    r"reference position,\s*(\S+) north latitude,\s*(\S+) east longitude,\s*(\S+) meters"
)
_GAGE_ASSUMED_SIGMA_M = {"east": 1e-3, "north": 1e-3, "vertical": 1.0}


def _read_gage(path: str | Path) -> TimeSeries:
    text = read_text_lines(path)
    head = next(
        (k for k, ln in enumerate(text) if ln.split(",")[0].strip().lower() == "date"), None
    )
    if head is None:
        raise file_error(path, "no 'Date, North (mm), ...' header line: not a GAGE CSV file?")
    meta = {
        ln.partition(",")[0].strip().lower(): ln.partition(",")[2].strip() for ln in text[:head]
    }
    site = meta.get("4-character id") or None
    if site is None:
        raise file_error(path, "no '4-character ID' header line.", line=head + 1)
    frame = meta.get("reference frame") or (
        text[0].rsplit(":", 1)[1].strip() if "Reference Frame" in text[0] else None
    )
    reference = None
    for number, line in enumerate(text[:head], start=1):
        if m := _GAGE_POSITION.match(line.strip().lower()):
            lat, lon, h = (
                parse_float(m.group(k), path, number, "Reference position") for k in (1, 2, 3)
            )
            reference = geodetic2ecef(np.array([lon]), np.array([lat]), np.array([h]))[0]
    fields = tuple(f.strip() for f in text[head].split(",") if f.strip())
    rows, numbers = [], []
    for number, line in enumerate(text[head + 1 :], start=head + 2):
        if not line.strip():
            continue
        parts = [f.strip() for f in line.split(",")]
        parts = parts[: len(fields)] + [""] * (len(fields) - len(parts))
        rows.append(parts)
        numbers.append(number)
    if not rows:
        raise file_error(path, "no data records.")
    t = _Table(str(path), fields, np.array(rows, dtype=str), np.array(numbers))
    columns = {}
    for k, name in enumerate(fields):
        if m := _GAGE_COLUMN.match(name.lower()):
            columns[m.group(1), bool(m.group(2))] = (k, 1e-3 if m.group(3) == "mm" else 1.0)
    notes = []
    enu, sig = np.zeros((len(rows), 3)), np.zeros((len(rows), 3))
    for c, comp in enumerate(("east", "north", "vertical")):
        if (comp, False) not in columns:
            if comp != "vertical":
                raise file_error(path, f"no {comp.title()} column.", line=head + 1)
            notes.append(f"{site}: no Vertical column: up taken as 0 with a 1 m sigma.")
        else:
            k, unit = columns[comp, False]
            enu[:, c] = t.numbers([k])[:, 0] * unit
        if (comp, True) in columns:
            k, unit = columns[comp, True]
            sig[:, c] = t.numbers([k])[:, 0] * unit
        else:
            sig[:, c] = _GAGE_ASSUMED_SIGMA_M[comp]
            if (comp, False) in columns:
                notes.append(
                    f"{site}: no {comp.title()} Std. Deviation column: "
                    f"{_GAGE_ASSUMED_SIGMA_M[comp] * 1e3:g} mm assumed (the white-noise "
                    "weights; the correlated models estimate their own)."
                )
    names = tuple(f"{c.title()} Std. Deviation" for c in ("east", "north", "vertical"))
    cov = _covariance(t, sig, np.zeros_like(sig), (*names, "", "", ""))
    when = _noon(_dates(t, 0, "%Y-%m-%d").astype("datetime64[D]"))
    return _series(t, site, "gage", when, enu, cov, reference, frame, notes=tuple(notes))


def _read_neu(path: str | Path) -> TimeSeries:
    text = read_text_lines(path)
    reference, frame, site = _header(text, path)
    t = _table(
        path, NEU, len(NEU), lambda ln: bool(ln.strip()) and not ln.lstrip().startswith("#"), text
    )
    v = t.numbers([1, 2, 3, 4, 5, 6, 7, 8])
    year, doy = v[:, 0].astype(int), v[:, 1].astype(int)
    leap = (year % 4 == 0) & ((year % 100 != 0) | (year % 400 == 0))
    bad = np.flatnonzero((doy < 1) | (doy > 365 + leap) | (v[:, 1] != doy))
    if bad.size:
        raise file_error(
            path, f"day of year {v[bad[0], 1]:g} is not a day of {year[bad[0]]}.",
            line=int(t.lines[bad[0]]), field="doy",
        )  # fmt: skip
    days = (year - 1970).astype("datetime64[Y]").astype("datetime64[D]") + (doy - 1).astype(
        "timedelta64[D]"
    )
    enu = v[:, [3, 2, 4]]
    cov = cov_from_sigma_corr(v[:, [6, 5, 7]], np.zeros((len(v), 3)))
    station = site or Path(path).name[:4].upper()
    notes: tuple[str, ...] = (f"{station}: no correlations in .neu (zero taken).",)
    if site is None:
        notes = (*notes, f"station id {station!r} taken from the file name.")
    return _series(t, station, "neu", _noon(days), enu, cov, reference, frame, notes)


def _read_jpl_series(path: str | Path) -> TimeSeries:
    t = _table(
        path, SERIES, len(SERIES), lambda ln: bool(ln.strip()) and not ln.lstrip().startswith("#")
    )
    v = t.numbers(list(range(1, 10)))
    ymdhms = t.numbers(list(range(11, 17))).astype(int)
    when = pd.to_datetime(
        pd.DataFrame(ymdhms, columns=["year", "month", "day", "hour", "minute", "second"]),
        errors="coerce",
    )
    if when.isna().any():
        k = int(np.flatnonzero(when.isna().to_numpy())[0])
        raise file_error(path, "not a date and time.", line=int(t.lines[k]), field="year")
    found: list[str] = []  # JPL's files hold "correlations" up to 1.5 (LHAS: 238 of 3762)
    cov = _covariance(t, v[:, 3:6], v[:, 6:9], SERIES[4:10], found)
    station = Path(path).name.split(".")[0].upper()
    notes = (f"station id {station!r} taken from the file name (JPL .series names none).", *found)
    return _series(
        t, station, "series", when.to_numpy().astype("datetime64[s]"), v[:, :3], cov, notes=notes
    )


def _read_csv(path: str | Path) -> TimeSeries:
    text = read_text_lines(path)
    reference, frame = None, None
    for number, line in enumerate(text[:5], start=1):
        if line.startswith("# reference_xyz_m:"):
            values = line.split(":", 1)[1].split()
            reference = np.array([parse_float(x, path, number, "reference_xyz_m") for x in values])
        elif line.startswith("# frame:"):
            frame = line.split(":", 1)[1].strip() or None
    header = next((k for k, ln in enumerate(text) if not ln.startswith("#")), None)
    if header is None or tuple(text[header].split(",")) != SERIES_CSV_COLUMNS:
        raise file_error(
            path, f"expected the header {','.join(SERIES_CSV_COLUMNS)}.", line=(header or 0) + 1
        )
    t = _table(
        path,
        SERIES_CSV_COLUMNS,
        len(SERIES_CSV_COLUMNS),
        lambda ln: bool(ln.strip()),
        [""] * (header + 1) + [ln.replace(",", " ") for ln in text[header + 1 :]],
    )
    site = _one_site(t)
    v = t.numbers(list(range(1, 11)))
    epochs = v[:, 0]
    if np.any(np.diff(epochs) <= 0):
        k = int(np.flatnonzero(np.diff(epochs) <= 0)[0]) + 1
        raise file_error(
            path, "epochs must strictly increase.", line=int(t.lines[k]), field="epoch"
        )
    return TimeSeries(
        site,
        epochs,
        v[:, 1:4],
        covariance_from_upper(v[:, 4:10]),
        reference,
        frame,
        str(path),
        "csv",
        t.lines,
    )


_READERS: dict[str, Callable[[str | Path], TimeSeries]] = {
    "tenv3": _read_tenv3,
    "tenv": _read_tenv,
    "txyz2": _read_txyz2,
    "pos": _read_pos,
    "gage": _read_gage,
    "neu": _read_neu,
    "series": _read_jpl_series,
    "xyz": _read_xyz,
    "csv": _read_csv,
}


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
