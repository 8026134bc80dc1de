"""The project's station CSV layout.

One line per station after a header naming the columns (any order, extra
columns ignored)::

    station,x_m,y_m,z_m,cov_xx_m2,cov_xy_m2,cov_xz_m2,cov_yy_m2,cov_yz_m2,cov_zz_m2[,epoch]

ECEF coordinates in metres; the six upper-triangle covariance elements in m^2;
``epoch`` optional, an ISO date (``1997-10-15``) or a decimal year (``1997.79``).
Lines starting with ``#`` are comments.
"""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import numpy as np
import pandas as pd

from geodesy._typing import FloatArray
from geodesy.covariance import validate_covariances
from geodesy.exceptions import GeodesyError, StationFileError
from geodesy.stations import StationSet

POSITION_COLUMNS = ("x_m", "y_m", "z_m")
COVARIANCE_COLUMNS = ("cov_xx_m2", "cov_xy_m2", "cov_xz_m2", "cov_yy_m2", "cov_yz_m2", "cov_zz_m2")
CSV_COLUMNS = ("station", *POSITION_COLUMNS, *COVARIANCE_COLUMNS)
"""Required columns, in the documented order."""
_UPPER = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


def read_station_csv(path: str | Path) -> StationSet:
    """Read one epoch from a station CSV file.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    StationSet

    Raises
    ------
    StationFileError
        Missing columns, a non-numeric or empty value, a duplicate station id,
        an invalid covariance or epoch; the message names file, line and field.

    Examples
    --------
    >>> s = read_station_csv("data/istanbul_1997-10.csv")
    >>> s.ids[:2], s.positions.shape, s.covariances.shape
    (('IST1', 'IST2'), (5, 3), (5, 3, 3))
    """
    path = Path(path)
    name = str(path)
    try:
        table = pd.read_csv(path, dtype=str, comment="#", skipinitialspace=True)
    except (OSError, pd.errors.ParserError, UnicodeDecodeError) as err:
        raise StationFileError(f"{name}: cannot be read as CSV ({err}).") from err
    except pd.errors.EmptyDataError:
        raise StationFileError(f"{name}: the file is empty.") from None
    table.columns = [c.strip() for c in table.columns]
    missing = [c for c in CSV_COLUMNS if c not in table.columns]
    if missing:
        raise StationFileError(
            f"{name}, line 1: missing column(s) {missing}; expected {','.join(CSV_COLUMNS)}."
        )
    if table.empty:
        raise StationFileError(f"{name}: no station lines after the header.")
    line_of = _line_numbers(path, len(table))

    ids = table["station"].fillna("").str.strip()
    for row, sid in enumerate(ids):
        if not sid:
            raise StationFileError(f"{name}, line {line_of[row]}, field 'station': empty id.")
    duplicated = ids[ids.duplicated()]
    if not duplicated.empty:
        row = int(duplicated.index[0])
        raise StationFileError(
            f"{name}, line {line_of[row]}, field 'station': duplicate station id {ids[row]!r}."
        )

    values = _numeric(table, (*POSITION_COLUMNS, *COVARIANCE_COLUMNS), name, line_of)
    positions = values[:, :3]
    cov = np.empty((len(table), 3, 3))
    for k, (i, j) in enumerate(_UPPER):
        cov[:, i, j] = cov[:, j, i] = values[:, 3 + k]
    station_ids = tuple(ids)
    try:
        validate_covariances(cov, len(table), name="covariance", ids=station_ids)
    except GeodesyError as err:
        raise StationFileError(f"{name}: {err}") from err

    if "epoch" in table.columns:
        epochs = np.array(
            [
                _decimal_year(v, name, line_of[row])
                for row, v in enumerate(table["epoch"].fillna(""))
            ]
        )
    else:
        epochs = np.full(len(table), np.nan)
    return StationSet(station_ids, positions, cov, epochs, name)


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
        parsed = pd.to_numeric(table[col].str.strip(), errors="coerce").to_numpy(dtype=float)
        bad = ~np.isfinite(parsed)
        if bad.any():
            row = int(np.argmax(bad))
            raise StationFileError(
                f"{name}, line {line_of[row]}, field {col!r}: "
                f"expected a finite number, got {table[col].iloc[row]!r}."
            )
        out[:, k] = parsed
    return out


def _decimal_year(text: str, name: str, line: int) -> float:
    """ISO date/datetime or decimal year -> decimal year; empty -> NaN."""
    text = text.strip()
    if not text:
        return float("nan")
    try:
        return float(text)
    except ValueError:
        pass
    try:
        when = dt.datetime.fromisoformat(text)
    except ValueError:
        raise StationFileError(
            f"{name}, line {line}, field 'epoch': expected an ISO date or a decimal year, "
            f"got {text!r}."
        ) from None
    start = dt.datetime(when.year, 1, 1, tzinfo=when.tzinfo)
    end = dt.datetime(when.year + 1, 1, 1, tzinfo=when.tzinfo)
    return when.year + (when - start) / (end - start)
