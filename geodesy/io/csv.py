"""The project's station CSV layout, in two variants.

One line per station after a header naming the columns (any order, extra
columns ignored, ``#`` lines are comments)::

    station,x_m,y_m,z_m,cov_xx_m2,cov_xy_m2,cov_xz_m2,cov_yy_m2,cov_yz_m2,cov_zz_m2[,epoch]
    station,x_m,y_m,z_m,sx_m,sy_m,sz_m,rxy,rxz,ryz[,epoch]

ECEF coordinates in metres; either the six upper-triangle covariance elements
in m^2, or standard deviations in m with the correlations XY, XZ, YZ.
``epoch`` is optional: an ISO date (``1997-10-15``) or a decimal year.

A *station velocity CSV* (:func:`read_velocity_csv`) is a station CSV of either variant
with an ``epoch`` on every line (the epoch of its position) and six more columns: each
station's constant velocity in local East, North, Up and its standard deviations, in
mm/yr (the units of a velocity table such as ``geodesy series velocity`` prints)::

    ...,epoch,ve_mm_per_yr,vn_mm_per_yr,vu_mm_per_yr,se_mm_per_yr,sn_mm_per_yr,su_mm_per_yr
"""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np
import pandas as pd

from geodesy._typing import FloatArray
from geodesy.covariance import cov_from_sigma_corr
from geodesy.epochs import parse_epoch
from geodesy.io._common import (
    check_sigma_corr,
    checked_covariances,
    file_error,
)
from geodesy.stations import StationSet

POSITION_COLUMNS = ("x_m", "y_m", "z_m")
COVARIANCE_COLUMNS = ("cov_xx_m2", "cov_xy_m2", "cov_xz_m2", "cov_yy_m2", "cov_yz_m2", "cov_zz_m2")
SIGMA_CORR_COLUMNS = ("sx_m", "sy_m", "sz_m", "rxy", "rxz", "ryz")
CSV_COLUMNS = ("station", *POSITION_COLUMNS, *COVARIANCE_COLUMNS)
"""Required columns of the covariance variant, in the documented order."""
SIGMA_CSV_COLUMNS = ("station", *POSITION_COLUMNS, *SIGMA_CORR_COLUMNS)
"""Required columns of the sigma + correlation variant."""
VELOCITY_COLUMNS = (
    "ve_mm_per_yr",
    "vn_mm_per_yr",
    "vu_mm_per_yr",
    "se_mm_per_yr",
    "sn_mm_per_yr",
    "su_mm_per_yr",
)
"""Velocity columns of a station velocity CSV: E, N, U velocity, then their sigmas (mm/yr)."""
_UPPER = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


def read_station_csv(path: str | Path, *, frame: str | None = None) -> StationSet:
    """Read one epoch from a station CSV file (either variant).

    Parameters
    ----------
    path : str or Path
    frame : str, optional
        Reference frame of the coordinates (the CSV layout has no place for it).

    Returns
    -------
    StationSet

    Raises
    ------
    StationFileError
        Missing columns, a non-numeric or empty value, a duplicate station id,
        an invalid covariance, sigma, correlation or epoch; the message names
        file, line and field.

    See Also
    --------
    write_station_csv
        The inverse.
    read_stations
        Any supported format, detected.

    Examples
    --------
    >>> s = read_station_csv("data/istanbul_1997-10.csv")
    >>> s.ids[:2], s.xyz.shape, s.cov.shape
    (('IST1', 'IST2'), (5, 3), (5, 3, 3))
    """
    path = Path(path)
    name = str(path)
    table = _table(path)
    variant = CSV_COLUMNS if "cov_xx_m2" in table.columns else SIGMA_CSV_COLUMNS
    missing = [c for c in variant if c not in table.columns]
    if missing:
        raise file_error(
            name,
            f"missing column(s) {missing}; expected {','.join(CSV_COLUMNS)} or "
            f"{','.join(SIGMA_CSV_COLUMNS)}.",
            line=1,
        )
    if table.empty:
        raise file_error(name, "no station lines after the header.")
    line_of = _line_numbers(path, len(table))

    ids = table["station"].fillna("").str.strip()
    for row, sid in enumerate(ids):
        if not sid:
            raise file_error(name, "empty id.", line=line_of[row], field="station")
    duplicated = ids[ids.duplicated()]
    if not duplicated.empty:
        row = int(duplicated.index[0])
        raise file_error(
            name, f"duplicate station id {ids[row]!r}.", line=line_of[row], field="station"
        )
    station_ids = tuple(ids)
    values = _numeric(table, variant[1:], name, line_of)
    if variant is CSV_COLUMNS:
        cov = np.empty((len(table), 3, 3))
        for k, (i, j) in enumerate(_UPPER):
            cov[:, i, j] = cov[:, j, i] = values[:, 3 + k]
    else:
        check_sigma_corr(values[:, 3:6], values[:, 6:9], name, line_of, SIGMA_CORR_COLUMNS)
        cov = cov_from_sigma_corr(values[:, 3:6], values[:, 6:9])
    cov = checked_covariances(cov, station_ids, name)

    epochs = np.full(len(table), np.nan)
    if "epoch" in table.columns:
        for row, text in enumerate(table["epoch"].fillna("")):
            if text.strip():
                try:
                    epochs[row] = parse_epoch(text)
                except ValueError as err:
                    raise file_error(name, f"{err}.", line=line_of[row], field="epoch") from None
    return StationSet(
        station_ids,
        values[:, :3],
        cov,
        epochs,
        frame=frame,
        source=name,
        metadata={"format": "csv", "variant": "sigma" if variant is SIGMA_CSV_COLUMNS else "cov"},
    )


def read_velocity_csv(
    path: str | Path, *, frame: str | None = None
) -> tuple[StationSet, FloatArray, FloatArray]:
    """Read a station velocity CSV: positions at their epochs and ENU velocities.

    Returns
    -------
    stations : StationSet
        Positions (ECEF, m) and covariances (m^2) at each line's ``epoch``.
    velocity_enu_mm_per_yr : (N, 3) float
        East, North, Up velocity, mm/yr, in the order of ``stations.ids``.
    sigma_enu_mm_per_yr : (N, 3) float
        Their standard deviations, mm/yr, positive.

    Raises
    ------
    StationFileError
        As :func:`read_station_csv`; a missing velocity column, a line without an
        epoch, a non-positive sigma, naming file, line and field.

    Examples
    --------
    >>> s, v, sv = read_velocity_csv("data/networks/cascadia_velocities.csv")
    >>> s.ids[:2], v.shape, bool((sv > 0).all())
    (('ALBH', 'KTBW'), (12, 3), True)
    """
    path = Path(path)
    name = str(path)
    stations = read_station_csv(path, frame=frame)
    table = _table(path)
    line_of = _line_numbers(path, len(table))
    missing = [c for c in ("epoch", *VELOCITY_COLUMNS) if c not in table.columns]
    if missing:
        raise file_error(
            name,
            f"missing column(s) {missing} of a station velocity CSV (epoch, then the E, N, U "
            f"velocities and sigmas in mm/yr: {','.join(VELOCITY_COLUMNS)}).",
            line=1,
        )
    undated = np.flatnonzero(~np.isfinite(stations.epochs))
    if undated.size:
        raise file_error(
            name,
            f"{stations.ids[undated[0]]}: no epoch (the epoch of the position its velocity "
            "starts from).",
            line=line_of[undated[0]],
            field="epoch",
        )
    values = _numeric(table, VELOCITY_COLUMNS, name, line_of)
    bad = np.argwhere(values[:, 3:] <= 0.0)
    if bad.size:
        row, k = bad[0]
        raise file_error(
            name,
            f"{stations.ids[row]}: a velocity sigma must be positive (mm/yr).",
            line=line_of[row],
            field=VELOCITY_COLUMNS[3 + k],
        )
    return stations, values[:, :3], values[:, 3:]


def write_station_csv(stations: StationSet, path: str | Path) -> None:
    """Write the covariance variant, with every float in shortest round-trip form (bit-exact)
    and the ids quoted (an id may hold a comma, a quote or a leading ``#``).

    See Also
    --------
    read_station_csv
        The inverse.
    """
    with Path(path).open("w", newline="", encoding="utf-8") as fh:
        out = csv.writer(fh, quoting=csv.QUOTE_NONNUMERIC, lineterminator="\n")
        out.writerow([*CSV_COLUMNS, "epoch"])
        for sid, xyz, c, t in zip(
            stations.ids, stations.xyz, stations.cov, stations.epochs, strict=True
        ):
            values = [*(float(v) for v in xyz), *(float(c[i, j]) for i, j in _UPPER)]
            out.writerow([sid, *values, float(t) if np.isfinite(t) else ""])


_TOO_MANY = re.compile(r"Expected (\d+) fields in line (\d+), saw (\d+)")
_OPEN_QUOTE = re.compile(r"EOF inside string starting at row (\d+)")


def _table(path: Path) -> pd.DataFrame:
    """The file's cells as strings, with stripped column names.

    The header is read as a row of its own: every line must then have no more fields
    than the header (pandas would otherwise take the first column of a file whose lines
    are longer as an index, shifting every value by a column).
    """
    try:
        raw = pd.read_csv(path, dtype=str, comment="#", skipinitialspace=True, header=None)
    except pd.errors.EmptyDataError:
        raise file_error(str(path), "the file is empty.") from None
    except pd.errors.ParserError as err:
        # pandas's tokenizer names the line; the message is said in the file's terms
        if m := _TOO_MANY.search(str(err)):
            raise file_error(
                str(path), f"{m[3]} fields, the header has {m[1]}.", line=int(m[2])
            ) from None
        if m := _OPEN_QUOTE.search(str(err)):
            raise file_error(
                str(path), 'a quoted field opened here is never closed (a lone ").',
                line=int(m[1]) + 1,
            ) from None  # fmt: skip
        raise file_error(str(path), "cannot be read as CSV (quoting or separators).") from None
    except (OSError, UnicodeDecodeError) as err:
        raise file_error(str(path), f"cannot be read as CSV ({err}).") from err
    table = raw.iloc[1:].reset_index(drop=True)
    table.columns = [str(c).strip() for c in raw.iloc[0]]
    return table


def _line_numbers(path: Path, n_rows: int) -> list[int]:
    """1-based file line of each data row (skipping comments and blank lines)."""
    lines = []
    with path.open(encoding="utf-8", errors="replace") as fh:
        for number, text in enumerate(fh, start=1):
            stripped = text.strip()
            if stripped and not stripped.startswith("#"):
                lines.append(number)
    return lines[1 : n_rows + 1]


def _numeric(
    table: pd.DataFrame, columns: tuple[str, ...], name: str, line_of: list[int]
) -> FloatArray:
    out = np.empty((len(table), len(columns)))
    for k, col in enumerate(columns):
        # to_numeric takes surrounding blanks itself (a str.strip pass costs as much again)
        parsed = pd.to_numeric(table[col], errors="coerce").to_numpy(dtype=float)
        bad = ~np.isfinite(parsed)
        if bad.any():
            row = int(np.argmax(bad))
            cell = table[col].iloc[row]
            got = "an empty field (or too few fields)" if pd.isna(cell) else repr(cell)
            raise file_error(
                name,
                f"expected a finite number, got {got}.",
                line=line_of[row],
                field=col,
            )
        out[:, k] = parsed
    return out
