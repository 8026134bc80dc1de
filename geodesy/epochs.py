"""Epochs: decimal years, ISO dates, SINEX ``YY:DDD:SSSSS`` — one convention for the package.

Every epoch the package stores is a **decimal year** (float): ``year +
(time since 1 Jan 00:00) / (length of that year)``, UTC/GPS time not
distinguished (a 19 s offset is 6e-7 yr, far below any use here).
"""

from __future__ import annotations

import datetime as dt
import math

from geodesy.exceptions import EpochError

EPOCH_RANGE_YEARS = (1900.0, 2200.0)
"""Epochs outside these decimal years are refused as input (no geodetic data lies there)."""
EpochLike = float | int | str | dt.date | dt.datetime
"""What callers may pass: a decimal year, an ISO date/datetime string, or a date."""


def decimal_year(when: dt.date | dt.datetime) -> float:
    """Decimal year of a date or datetime (naive datetimes are taken as UTC).

    Examples
    --------
    >>> decimal_year(dt.date(2020, 7, 2))
    2020.5
    """
    if not isinstance(when, dt.datetime):
        when = dt.datetime(when.year, when.month, when.day)
    when = when.replace(tzinfo=None) if when.tzinfo is None else when.astimezone(dt.UTC)
    start = dt.datetime(when.year, 1, 1, tzinfo=when.tzinfo)
    end = dt.datetime(when.year + 1, 1, 1, tzinfo=when.tzinfo)
    return when.year + (when - start) / (end - start)


def from_year_doy_seconds(year: int, doy: int, seconds: float) -> float:
    """Decimal year of day-of-year ``doy`` (1 = 1 January) plus ``seconds``."""
    start = dt.datetime(year, 1, 1)
    return decimal_year(start + dt.timedelta(days=doy - 1, seconds=seconds))


def parse_epoch(value: EpochLike) -> float:
    """Decimal year from a decimal year, an ISO date/datetime string, or a date.

    Raises
    ------
    EpochError
        The text is neither a number nor an ISO date, or the epoch is not finite or
        outside :data:`EPOCH_RANGE_YEARS` (a ``ValueError``).

    Examples
    --------
    >>> parse_epoch("2020-07-02"), parse_epoch(2020.5)
    (2020.5, 2020.5)
    """
    return _in_range(_parse(value), value)


def _parse(value: EpochLike) -> float:
    if isinstance(value, dt.date):
        return decimal_year(value)
    if isinstance(value, bool):
        raise EpochError(f"expected an ISO date or a decimal year, got {value!r}")
    if isinstance(value, int | float):
        return float(value)
    text = str(value).strip()
    try:
        return float(text)
    except ValueError:
        pass
    try:
        when = dt.datetime.fromisoformat(text)
    except ValueError:
        raise EpochError(f"expected an ISO date or a decimal year, got {text[:40]!r}") from None
    try:
        return decimal_year(when)
    except OverflowError:  # its UTC time is outside what a datetime holds (year 1-9999)
        raise EpochError(f"epoch {text[:40]!r} is outside the years 1-9999 in UTC") from None


def _in_range(year: float, value: EpochLike) -> float:
    low, high = EPOCH_RANGE_YEARS
    if not (math.isfinite(year) and low <= year <= high):
        raise EpochError(
            f"epoch {str(value)[:40]!r} is not a decimal year between {low:g} and {high:g}"
        )
    return year


def to_datetime(year: float) -> dt.datetime:
    """Inverse of :func:`decimal_year` (naive datetime)."""
    whole = int(year // 1)
    start = dt.datetime(whole, 1, 1)
    length = dt.datetime(whole + 1, 1, 1) - start
    return start + (year - whole) * length
