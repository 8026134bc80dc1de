"""Readers (and writers) for station files; :func:`read_stations` picks the format."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from geodesy.epochs import EpochLike
from geodesy.exceptions import StationFileError
from geodesy.io.csv import (
    CSV_COLUMNS,
    SIGMA_CSV_COLUMNS,
    VELOCITY_COLUMNS,
    read_station_csv,
    read_velocity_csv,
    write_station_csv,
)
from geodesy.io.ngl import read_tenv3, read_txyz2
from geodesy.io.ngl import record_epochs as ngl_record_epochs
from geodesy.io.pbo import read_pos
from geodesy.io.pbo import record_epochs as pos_record_epochs
from geodesy.io.sinex import read_sinex, sinex_stations, write_sinex
from geodesy.io.sinex_constraints import SINEX_CONSTRAINTS, SinexConstraints, remove_constraints
from geodesy.stations import StationSet

FORMATS = ("sinex", "csv", "tenv3", "txyz2", "pos")
"""Formats :func:`read_stations` reads."""
TIME_SERIES_FORMATS = ("tenv3", "txyz2", "pos")

__all__ = [
    "CSV_COLUMNS",
    "FORMATS",
    "SIGMA_CSV_COLUMNS",
    "SINEX_CONSTRAINTS",
    "TIME_SERIES_FORMATS",
    "VELOCITY_COLUMNS",
    "detect_format",
    "read_sinex",
    "read_station_csv",
    "read_stations",
    "read_velocity_csv",
    "remove_constraints",
    "sinex_stations",
    "time_series_epochs",
    "write_sinex",
    "write_station_csv",
]


def detect_format(path: str | Path) -> str:
    """The format of a station file from its content (not its name).

    Raises
    ------
    StationFileError
        The content matches none of :data:`FORMATS`.
    """
    try:
        with Path(path).open("rb") as fh:
            head = fh.read(4096).decode("utf-8", errors="replace")
    except OSError as err:
        raise StationFileError(f"{path}: cannot be read ({err.strerror or err}).") from err
    lines = [ln for ln in head.splitlines() if ln.strip()]
    if not lines:
        raise StationFileError(f"{path}: the file is empty.")
    first = lines[0]
    if first.startswith("%=SNX"):
        return "sinex"
    if first.startswith("PBO Station Position Time Series") or any(
        ln.startswith("4-character ID") for ln in lines[:12]
    ):
        return "pos"
    if "station" in first.split(",")[0].lower() and "," in first:
        return "csv"
    data = next((ln for ln in lines if not ln.lstrip().startswith(("#", "site"))), first)
    parts = data.split()
    if len(parts) >= 20 and _is_number(parts[2]) and len(parts[1]) == 7:
        return "tenv3"
    if len(parts) >= 12 and _is_number(parts[2]) and len(parts[1]) == 7:
        return "txyz2"
    raise StationFileError(
        f"{path}: line 1: the format is not recognised (expected one of {FORMATS}); "
        "name it with the format option to read it as one.",
        option="format",
    )


def time_series_epochs(path: str | Path, *, format: str | None = None) -> tuple[str, np.ndarray]:
    """Station id and the epochs (decimal years) of the records of a time-series file.

    Raises
    ------
    StationFileError
        Not a time-series format, or a malformed file.
    """
    fmt = format or detect_format(path)
    if fmt not in TIME_SERIES_FORMATS:
        raise StationFileError(f"{path}: {fmt} is not a time-series format {TIME_SERIES_FORMATS}.")
    if fmt == "pos":
        return pos_record_epochs(path)
    return ngl_record_epochs(path, fmt)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_stations(
    path: str | Path | Sequence[str | Path],
    *,
    format: str | None = None,
    epoch: EpochLike | None = None,
    frame: str | None = None,
    constraints: SinexConstraints = "keep",
) -> StationSet:
    """Read one epoch of station coordinates with covariances from file(s).

    Parameters
    ----------
    path : path or sequence of paths
        A SINEX or CSV file of a network, or time-series files (one station
        each; several are joined into one set).
    format : {"sinex", "csv", "tenv3", "txyz2", "pos"}, optional
        Detected from the content when not given.
    epoch : float or str, optional
        Decimal year or ISO date. Required for time series (the record within
        half a day is taken); for SINEX it selects the solution segment and
        propagates with the velocities when the file has them.
    frame : str, optional
        Reference frame of files that do not name one; must agree with a frame
        a file names.
    constraints : {"keep", "remove"}
        SINEX only: ``"remove"`` takes the solution of the data alone, without its
        a-priori datum constraints (:func:`remove_constraints`); other formats carry
        none and are read as they are.

    Returns
    -------
    StationSet
        ``ids``, ``xyz`` (n, 3) m, ``cov`` (n, 3, 3) m^2, ``full_cov`` (3n, 3n)
        m^2 or None, ``epochs``, ``frame``, ``source``, ``notes``, ``metadata``.

    Raises
    ------
    StationFileError
        Anything wrong with a file; the message names file, line, block and field.

    See Also
    --------
    geodesy.io.read_sinex
        The whole SINEX solution (estimates, matrices, epochs).
    geodesy.io.read_station_csv
        The station CSV.
    geodesy.timeseries.read_series
        A station's time series.
    """
    paths = [path] if isinstance(path, str | Path) else list(path)
    if not paths:
        raise StationFileError("read_stations: no file given.")
    if constraints not in SINEX_CONSTRAINTS:
        raise StationFileError(
            f"read_stations: constraints must be one of {SINEX_CONSTRAINTS}, got {constraints!r}."
        )
    sets = [_read_one(p, format, epoch, frame, constraints) for p in paths]
    return sets[0] if len(sets) == 1 else _join(sets)


def _read_one(
    path: str | Path,
    format: str | None,
    epoch: EpochLike | None,
    frame: str | None,
    constraints: SinexConstraints,
) -> StationSet:
    fmt = format or detect_format(path)
    if fmt not in FORMATS:
        raise StationFileError(f"{path}: unknown format {fmt!r}; expected one of {FORMATS}.")
    if fmt == "sinex":
        solution = read_sinex(path)
        if constraints == "remove":
            solution = remove_constraints(solution)
        return sinex_stations(solution, epoch=epoch, frame=frame)
    if fmt == "csv":
        return read_station_csv(path, frame=frame)
    reader = {"tenv3": read_tenv3, "txyz2": read_txyz2, "pos": read_pos}[fmt]
    return reader(path, epoch=epoch, frame=frame)


def _join(sets: list[StationSet]) -> StationSet:
    ids = tuple(i for s in sets for i in s.ids)
    seen: dict[str, str] = {}
    for s in sets:
        for i in s.ids:
            if i in seen:
                raise StationFileError(f"{s.source}: station {i!r} also in {seen[i]}.")
            seen[i] = s.source
    frames = {s.frame for s in sets if s.frame}
    if len(frames) > 1:
        raise StationFileError(
            f"the files are in different frames {sorted(frames)}; read them "
            "separately and transform one."
        )
    return StationSet(
        ids=ids,
        xyz=np.concatenate([s.xyz for s in sets]),
        cov=np.concatenate([s.cov for s in sets]),
        epochs=np.concatenate([s.epochs for s in sets]),
        frame=frames.pop() if frames else None,
        source=", ".join(s.source for s in sets),
        notes=tuple(n for s in sets for n in s.notes),
        metadata={"format": sets[0].metadata.get("format"), "files": [s.source for s in sets]},
    )
