"""One reader per series format (NGL tenv3, tenv, txyz2, xyz; PBO pos; GAGE csv; neu; JPL
series; the project's csv), each to a :class:`~geodesy.timeseries.series.TimeSeries`."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from geodesy._typing import FloatArray
from geodesy.covariance import cov_from_sigma_corr
from geodesy.frames import geodetic2ecef
from geodesy.io._common import file_error, parse_float, read_text_lines
from geodesy.io.ngl import is_record as ngl_record
from geodesy.timeseries.columns import (
    NEU,
    POS,
    SERIES,
    TENV,
    TENV3,
    TXYZ2,
    XYZ,
    _covariance,
    _dates,
    _from_xyz,
    _mjd_noon,
    _noon,
    _one_site,
    _series,
    _Table,
    _table,
)
from geodesy.timeseries.series import SERIES_CSV_COLUMNS, TimeSeries, covariance_from_upper


def _read_tenv3(path: str | Path) -> TimeSeries:
    t = _table(path, TENV3, ngl_record)
    site = _one_site(t)
    v = t.numbers([7, 8, 9, 10, 11, 12, *range(14, 23)])
    enu = np.column_stack([v[:, 0] + v[:, 1], v[:, 2] + v[:, 3], v[:, 4] + v[:, 5]])
    lat, lon, h = v[0, 12], (v[0, 13] + 180.0) % 360.0 - 180.0, v[0, 14]
    reference = geodetic2ecef(np.array([lon]), np.array([lat]), np.array([h]))[0]
    cov = _covariance(t, v[:, 6:9], v[:, 9:12], TENV3[14:20])
    note = f"{site}: E/N/U from NGL's integer + fraction parts, counted from the first record."
    return _series(t, site, "tenv3", _mjd_noon(t, 3), enu - enu[0], cov, reference, notes=(note,))


def _read_tenv(path: str | Path) -> TimeSeries:
    t = _table(path, TENV, ngl_record)
    site = _one_site(t)
    v = t.numbers(list(range(6, 9)) + list(range(10, 16)))
    cov = _covariance(t, v[:, 3:6], v[:, 6:9], TENV[10:16])
    note = f"{site}: displacements only (.tenv gives no position)."
    return _series(t, site, "tenv", _mjd_noon(t, 3), v[:, :3], cov, notes=(note,))


def _read_txyz2(path: str | Path) -> TimeSeries:
    t = _table(path, TXYZ2, ngl_record, min_fields=12)
    site = _one_site(t)
    when = _noon(_dates(t, 1, "%y%b%d"))
    return _from_xyz(t, site, "txyz2", when, t.numbers(list(range(3, 12))), (0, 2, 1))


def _read_xyz(path: str | Path) -> TimeSeries:
    t = _table(path, XYZ, ngl_record)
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
    t = _table(path, POS, lambda ln: bool(_POS_RECORD.match(ln)), text, min_fields=24)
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
    t = _table(path, NEU, text=text)
    v = t.numbers([1, 2, 3, 4, 5, 6, 7, 8])
    year, doy = v[:, 0].astype(int), v[:, 1].astype(int)
    leap = (year % 4 == 0) & ((year % 100 != 0) | (year % 400 == 0))
    t.refuse(
        (doy < 1) | (doy > 365 + leap) | (v[:, 1] != doy),
        "doy",
        lambda k: f"day of year {v[k, 1]:g} is not a day of {year[k]}.",
    )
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
    t = _table(path, SERIES)
    v = t.numbers(list(range(1, 10)))
    ymdhms = t.numbers(list(range(11, 17))).astype(int)
    when = pd.to_datetime(
        pd.DataFrame(ymdhms, columns=["year", "month", "day", "hour", "minute", "second"]),
        errors="coerce",
    )
    t.refuse(when.isna().to_numpy(), "year", lambda k: "not a date and time.")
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
        lambda ln: bool(ln.strip()),
        [""] * (header + 1) + [ln.replace(",", " ") for ln in text[header + 1 :]],
    )
    site = _one_site(t)
    v = t.numbers(list(range(1, 11)))
    epochs = v[:, 0]
    t.refuse(
        np.concatenate([[False], np.diff(epochs) <= 0]),
        "epoch",
        lambda k: "epochs must strictly increase.",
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
