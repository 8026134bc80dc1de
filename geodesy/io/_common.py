"""Pieces shared by the station-file readers: error messages and covariance assembly."""

from __future__ import annotations

import calendar
from collections.abc import Callable
from pathlib import Path

import numpy as np

from geodesy._typing import FloatArray
from geodesy.covariance import validate_covariances
from geodesy.exceptions import GeodesyError, StationFileError

MAX_FILE_BYTES = 512 * 2**20
"""Largest station file a reader accepts (512 MiB)."""


def file_error(
    path: str | Path,
    message: str,
    *,
    line: int | None = None,
    block: str | None = None,
    field: str | None = None,
) -> StationFileError:
    """A :class:`StationFileError` whose message names file, line, block and field."""
    where = [str(path)]
    if line is not None:
        where.append(f"line {line}")
    if block is not None:
        where.append(f"block {block}")
    if field is not None:
        where.append(f"field {field!r}")
    return StationFileError(f"{', '.join(where)}: {message}")


def read_text_lines(path: str | Path) -> list[str]:
    """The lines of a text file (without line ends), with size and decoding checked."""
    p = Path(path)
    try:
        size = p.stat().st_size
        if size > MAX_FILE_BYTES:
            raise file_error(p, f"file of {size} bytes exceeds the limit of {MAX_FILE_BYTES}.")
        data = p.read_bytes()
    except OSError as err:
        raise file_error(p, f"cannot be read ({err.strerror or err}).") from err
    if b"\x00" in data:
        raise file_error(p, "binary content (NUL bytes); expected a text file.")
    return data.decode("utf-8", errors="replace").splitlines()


def split_records(
    path: str | Path,
    fields: tuple[str, ...],
    min_fields: int,
    is_record: Callable[[str], bool],
    text: list[str] | None = None,
) -> tuple[list[list[str]], list[int]]:
    """The blank-separated fields of the lines ``is_record`` accepts, and their line
    numbers (1-based); ``text`` the file's lines when they were read already.

    Raises
    ------
    StationFileError
        A record with fewer than ``min_fields`` fields (the first missing one named), or
        no record at all.
    """
    rows, numbers = [], []
    for number, line in enumerate(read_text_lines(path) if text is None else text, start=1):
        if not is_record(line):
            continue
        parts = line.split()
        if len(parts) < min_fields:
            raise file_error(
                path,
                f"expected at least {min_fields} fields, got {len(parts)}.",
                line=number,
                field=fields[len(parts)] if len(parts) < len(fields) else None,
            )
        rows.append(parts)
        numbers.append(number)
    if not rows:
        raise file_error(path, "no data records.")
    return rows, numbers


def parse_float(
    text: str, path: str | Path, line: int, field: str, block: str | None = None
) -> float:
    """A finite float from a fixed-width field; Fortran ``D`` exponents accepted."""
    t = text.strip().replace("D", "E").replace("d", "e")
    try:
        value = float(t)
    except ValueError:
        raise file_error(
            path, f"expected a number, got {text.strip()!r}.", line=line, block=block, field=field
        ) from None
    if not np.isfinite(value):
        raise file_error(
            path, f"expected a finite number, got {t!r}.", line=line, block=block, field=field
        )
    return value


def checked_covariances(cov: FloatArray, ids: tuple[str, ...], path: str | Path) -> FloatArray:
    """Validate covariance blocks and re-raise as a file error naming station and line."""
    try:
        return validate_covariances(cov, len(ids), name="covariance", ids=ids)
    except GeodesyError as err:
        raise file_error(path, str(err)) from err


def check_sigma_corr(
    sigma: FloatArray, corr: FloatArray, path: str | Path, lines: list[int], names: tuple[str, ...]
) -> None:
    """Sigmas must be positive, correlations in [-1, 1]; errors name line and field.

    ``names`` are the six field names: three sigmas, then three correlations.
    """
    checks = (
        (sigma, sigma > 0, 0, "a standard deviation must be positive"),
        (corr, np.abs(corr) <= 1, 3, "a correlation must lie in [-1, 1]"),
    )
    for values, ok, offset, rule in checks:
        if not ok.all():
            row, col = np.argwhere(~ok)[0]
            raise file_error(
                path, f"{rule}, got {values[row, col]}.", line=lines[row], field=names[offset + col]
            )


TIME_SERIES_TOLERANCE_DAYS = 0.5
"""A time-series record is taken for an epoch when it lies within half a day of it
(inclusive: the noon record of a date given as its midnight is exactly half a day off)."""


def _days_in_year(epoch: float) -> float:
    year = int(np.floor(epoch))
    return 366.0 if calendar.isleap(year) else 365.0


def select_record(
    times: FloatArray, epoch: float | None, path: str | Path, lines: list[int]
) -> int:
    """Index of the record of a time series at ``epoch`` (decimal years).

    Of two records equally near, the later: a date names its day, whose noon record
    follows its midnight (the daily solutions of PBO, NGL and others are at noon).

    Raises
    ------
    StationFileError
        No epoch given, or no record within :data:`TIME_SERIES_TOLERANCE_DAYS`.
    """
    if epoch is None:
        raise file_error(
            path,
            f"a time-series file ({len(times)} records, {times.min():.4f}-{times.max():.4f}) "
            "needs an epoch to pick a record.",
        )
    days = (times - epoch) * _days_in_year(epoch)
    # nearest first, then the later of a tie (1e-6 d: the rounding of decimal years)
    k = int(np.lexsort((-days, np.round(np.abs(days), 6)))[0])
    if abs(days[k]) > TIME_SERIES_TOLERANCE_DAYS + 1e-6:
        raise file_error(
            path,
            f"no record within half a day of {epoch:.4f}; the nearest is {times[k]:.4f}.",
            line=lines[k],
        )
    return k
