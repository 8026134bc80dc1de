"""The columns of a series file as arrays (whitespace-separated tables, dates, covariances
from sigmas and correlations), shared by every format's reader."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from geodesy._typing import FloatArray
from geodesy.covariance import cov_from_sigma_corr
from geodesy.io._common import file_error, parse_float, split_records
from geodesy.io.ngl import TENV3_FIELDS, TXYZ2_FIELDS
from geodesy.io.pbo import POS_FIELDS
from geodesy.timeseries.series import TimeSeries, enu_from_ecef

_MJD0 = np.datetime64("1858-11-17T00:00:00", "s")


TENV3, TXYZ2, POS = TENV3_FIELDS, TXYZ2_FIELDS, POS_FIELDS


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

    def refuse(self, bad: np.ndarray, field: str, message: Callable[..., str]) -> None:
        """Raise the file error of the first record where ``bad`` (n,) bool holds, naming
        its line and ``field``; ``message(k)`` says what is wrong with record ``k``."""
        if bad.any():
            k = int(np.argmax(bad))
            raise file_error(self.path, message(k), line=int(self.lines[k]), field=field)


def _data_line(line: str) -> bool:
    """Neither blank nor a comment (``#``)."""
    return bool(line.strip()) and not line.lstrip().startswith("#")


def _table(
    path: str | Path,
    fields: tuple[str, ...],
    is_record: Callable[[str], bool] = _data_line,
    text: list[str] | None = None,
    *,
    min_fields: int | None = None,
) -> _Table:
    """The records of ``path`` (or of its lines ``text``) that ``is_record`` accepts
    (default: the lines neither blank nor comments), as text fields with their line
    numbers; a record of fewer than ``min_fields`` fields (default: all) is an error."""
    required = len(fields) if min_fields is None else min_fields
    rows, numbers = split_records(path, fields, required, is_record, text)
    rows = [parts[: len(fields)] + [""] * (len(fields) - len(parts)) for parts in rows]
    return _Table(str(path), fields, np.array(rows, dtype=str), np.array(numbers))


def _one_site(table: _Table, col: int = 0) -> str:
    site = table.cells[0, col]
    table.refuse(
        table.cells[:, col] != site,
        table.fields[col],
        lambda k: f"station {str(table.cells[k, col])!r} in a file of {str(site)!r}.",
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
    table.refuse(
        parsed.isna().to_numpy(), table.fields[col], lambda k: f"not a date: {str(values[k])!r}."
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
    for c in range(3):
        table.refuse(
            ~(sig[:, c] >= 0), names[c], lambda k, c=c: f"negative standard deviation {sig[k, c]}."
        )
        table.refuse(
            ~(np.abs(corr[:, c]) <= 1),
            names[3 + c],
            lambda k, c=c: f"correlation {corr[k, c]} outside [-1, 1].",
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
