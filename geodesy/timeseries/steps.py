"""Step lists: the epochs of offsets (equipment changes, earthquakes) per station.

:func:`read_steps` reads the layout of the Nevada Geodetic Laboratory's ``steps.txt``
(``http://geodesy.unr.edu/NGLStationPages/steps_readme.txt``), blank-separated, one
step a line::

    SITE  YYMMMDD  1  <equipment change, free text>
    SITE  YYMMMDD  2  <threshold km>  <distance km>  <magnitude>  <USGS event id>

code 1 an equipment change from the IGS site log (antenna, receiver or firmware),
code 2 a possible earthquake step (the epicentre within ``10^(0.5 M - 0.8)`` km of the
station). Two-digit years are those of POSIX ``%y`` (69-99 the 1900s, 00-68 the 2000s;
NGL's series begin in the 1990s). A step is put at 00:00 of its date, so the daily
solution of that day (12:00) is the first after it. Lines that are empty or begin with
``#`` are skipped.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from geodesy.io._common import file_error, parse_float, read_text_lines

StepKind = Literal["equipment", "earthquake"]
_KINDS: dict[str, StepKind] = {"1": "equipment", "2": "earthquake"}
_EARTHQUAKE_FIELDS = ("threshold_km", "distance_km", "magnitude", "event_id")


@dataclass(frozen=True)
class StepEntry:
    """One line of a step list."""

    station: str
    date: dt.date
    kind: StepKind
    detail: str
    """The equipment change (code 1), or magnitude, distance and event (code 2)."""
    line: int


def read_steps(path: str | Path) -> tuple[StepEntry, ...]:
    """The steps of a step list in NGL's layout, in file order.

    Raises
    ------
    StationFileError
        A line with fewer than three fields, a date that is not YYMMMDD, a code other
        than 1 or 2, an earthquake line without its four fields or with a distance or
        magnitude that is not a number (file, line and field named); nothing is
        returned from a file with an error.
    """
    entries = []
    for number, text in enumerate(read_text_lines(path), start=1):
        parts = text.split()
        if not parts or parts[0].startswith("#"):
            continue
        if len(parts) < 3:
            raise file_error(
                path,
                f"expected station, date and code, got {len(parts)} fields.",
                line=number,
                field=("date", "code")[len(parts) - 1],
            )
        try:
            date = dt.datetime.strptime(parts[1].title(), "%y%b%d").date()
        except ValueError:
            raise file_error(
                path, f"not a YYMMMDD date: {parts[1]!r}.", line=number, field="date"
            ) from None
        kind = _KINDS.get(parts[2])
        if kind is None:
            raise file_error(
                path,
                f"step code {parts[2]!r}: expected 1 (equipment) or 2 (earthquake).",
                line=number,
                field="code",
            )
        detail = " ".join(parts[3:])
        if kind == "earthquake":
            if len(parts) < 7:
                raise file_error(
                    path,
                    "an earthquake step needs threshold_km, distance_km, magnitude and event_id.",
                    line=number,
                    field=_EARTHQUAKE_FIELDS[max(0, len(parts) - 3)],
                )
            distance, magnitude = (
                parse_float(parts[k], path, number, _EARTHQUAKE_FIELDS[k - 3]) for k in (4, 5)
            )
            detail = f"M{magnitude:g} at {distance:g} km ({parts[6]})"
        entries.append(StepEntry(parts[0].upper(), date, kind, detail, number))
    return tuple(entries)


def station_steps(entries: tuple[StepEntry, ...], station: str) -> tuple[dt.date, ...]:
    """The distinct dates of ``station``'s steps (case-insensitive id), in time order."""
    return tuple(sorted({e.date for e in entries if e.station == station.upper()}))
