"""EarthScope/PBO (GAMIT/GLOBK ``tssum``) position time series ``.pos``.

Header lines up to the field-description block name the station (``4-character
ID``) and the frame (``Reference Frame :`` on the first line in version 1.1.0,
``XYZ Reference position : ... (IGS14)``). Data records, parsed by field position:
YYYYMMDD, HHMMSS, MJD, X, Y, Z, Sx, Sy, Sz, Rxy, Rxz, Ryz (m), NLat, Elong,
Height, dN, dE, dU, Sn, Se, Su, Rne, Rnu, Reu, Soln. The XYZ values and their
full 3x3 covariance are used.
"""

from __future__ import annotations

import datetime as dt
import re
from pathlib import Path

import numpy as np

from geodesy.covariance import cov_from_sigma_corr
from geodesy.epochs import EpochLike, decimal_year, parse_epoch
from geodesy.io._common import (
    check_sigma_corr,
    checked_covariances,
    file_error,
    parse_float,
    read_text_lines,
    select_record,
)
from geodesy.stations import StationSet

POS_FIELDS = (
    "YYYYMMDD", "HHMMSS", "MJD", "X", "Y", "Z", "Sx", "Sy", "Sz", "Rxy", "Rxz", "Ryz", "NLat",
    "Elong", "Height", "dN", "dE", "dU", "Sn", "Se", "Su", "Rne", "Rnu", "Reu", "Soln",
)  # fmt: skip
_RECORD = re.compile(r"^\s*\d{8}\s+\d{6}\s")


def read_pos(
    path: str | Path, *, epoch: EpochLike | None = None, frame: str | None = None
) -> StationSet:
    """The record of a PBO ``.pos`` file at ``epoch`` as a one-station set.

    Raises
    ------
    StationFileError
        No ``4-character ID`` header line, too few fields, non-numeric values,
        bad sigmas or correlations, no record at the epoch.
    """
    site, file_frame, rows, lines, times = _read(path)
    k = select_record(times, None if epoch is None else parse_epoch(epoch), path, lines)
    v = np.array(
        [parse_float(x, path, lines[k], POS_FIELDS[3 + i]) for i, x in enumerate(rows[k][3:12])]
    )
    check_sigma_corr(v[None, 3:6], v[None, 6:9], path, [lines[k]], POS_FIELDS[6:12])
    cov = checked_covariances(cov_from_sigma_corr(v[None, 3:6], v[None, 6:9]), (site,), path)
    if frame is not None and file_frame is not None:
        from geodesy.frames import normalize_frame

        if normalize_frame(frame) != normalize_frame(file_frame):
            raise file_error(path, f"the file is in {file_frame}, but frame={frame!r} was given.")
    return StationSet(
        ids=(site,),
        xyz=v[None, :3],
        cov=cov,
        epochs=times[k : k + 1],
        frame=file_frame or frame,
        source=str(path),
        notes=(f"{site}: record of {rows[k][0]} {rows[k][1]} (line {lines[k]}).",),
        metadata={
            "format": "pos",
            "line": lines[k],
            "solution": rows[k][24] if len(rows[k]) > 24 else "",
        },
    )


def _read(path: str | Path) -> tuple[str, str | None, list[list[str]], list[int], np.ndarray]:
    """Site, frame, data rows, their line numbers and epochs (decimal years) of a .pos file."""
    lines_text = read_text_lines(path)
    site, file_frame = None, None
    rows, lines = [], []
    for number, text in enumerate(lines_text, start=1):
        if _RECORD.match(text):
            parts = text.split()
            if len(parts) < 24:
                raise file_error(
                    path,
                    f"expected 25 fields, got {len(parts)}.",
                    line=number,
                    field=POS_FIELDS[len(parts)],
                )
            rows.append(parts)
            lines.append(number)
        elif text.startswith("4-character ID"):
            site = text.partition(":")[2].strip()
            if not site:
                raise file_error(path, "the '4-character ID' line names no station.", line=number)
        elif "Reference Frame" in text and ":" in text:
            file_frame = text.rsplit(":", 1)[1].strip() or None
        elif text.startswith("XYZ Reference position") and file_frame is None:
            m = re.search(r"\(([^)]+)\)", text)
            file_frame = m.group(1) if m else None
    if site is None:
        raise file_error(path, "no '4-character ID' header line: not a PBO .pos file?")
    if not rows:
        raise file_error(path, "no data records.")
    times = np.empty(len(rows))
    for r, (parts, line) in enumerate(zip(rows, lines, strict=True)):
        try:
            when = dt.datetime.strptime(parts[0] + parts[1], "%Y%m%d%H%M%S")
        except ValueError:
            raise file_error(
                path, f"not a date and time: {parts[0]} {parts[1]}.", line=line, field="YYYYMMDD"
            ) from None
        times[r] = decimal_year(when)
    return site, file_frame, rows, lines, times


def record_epochs(path: str | Path) -> tuple[str, np.ndarray]:
    """Site and record epochs (decimal years) of a ``.pos`` file."""
    site, _, _, _, times = _read(path)
    return site, times
