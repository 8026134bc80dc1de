"""The layout of SINEX 0.05, 1.x and 2.x files: columns, blocks, epochs.

From version 1.00 on, SINEX is "strictly fixed format" (the change list of 1.00,
item 2) and is parsed by its column positions (IERS SINEX 2.02, 0-based half-open
slices):

* ``SOLUTION/ESTIMATE``: INDEX [1:6], TYPE [7:13], CODE [14:18], PT [19:21],
  SOLN [22:26], REF_EPOCH [27:39], UNIT [40:44], S [45:46], VALUE [47:68],
  STD_DEV [69:80].
* ``SOLUTION/MATRIX_ESTIMATE {L|U} {COVA|CORR|INFO}``: ROW [1:6], COL [7:12],
  then up to three values [13:34], [35:56], [57:78] for columns COL..COL+2.
  Indices are ESTIMATE indices; omitted elements are zero. CORR holds standard
  deviations on its diagonal; INFO is the normal matrix and is inverted.
* ``SOLUTION/EPOCHS``: CODE [1:5], PT [6:8], SOLN [9:13], T [14:15],
  START [16:28], END [29:41], MEAN [42:54].
* ``SITE/ID``: CODE [1:5], PT [6:8], DOMES [9:18], T [19:20], DESCRIPTION [21:43].
* ``SOLUTION/STATISTICS``: label [1:31], value from column 31 (any numeric format).

Version 0.05 (the IGS densification pilot's weekly files of 1995-1996) fixed the
order of the fields but not their columns: in the real IfAG file of GPS week 845
TYPE is 4 characters (``STAX``, columns [7:11]), every later field sits 2 columns
to the left of 1.00's, VALUE and STD_DEV are 20 and 14 characters wide
(``.41219485842170E+07``, no leading zero) and units are upper case (``M``).
Its SOLUTION/ESTIMATE, SOLUTION/EPOCHS and matrix lines are therefore read as
blank-separated fields in the order above (every field of those lines is
filled, so nothing is lost); SITE/ID keeps its columns (its description holds
blanks, and its columns are those of 1.00).

Epochs are ``YY:DDD:SSSSS`` (YY <= 50 means 20YY) or ``YYYY:DDD:SSSSS``;
``00:000:00000`` means unset. A site is (CODE, PT, SOLN).
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from geodesy.epochs import from_year_doy_seconds, to_datetime
from geodesy.io._common import file_error

POSITION = ("STAX", "STAY", "STAZ")

VELOCITY = ("VELX", "VELY", "VELZ")

_EPOCH_RE = re.compile(r"^(\d{2}|\d{4}):(\d{3}):(\d{5})$")

_VERSION_RE = re.compile(r"0\.0[45]|[12]\.\d\d")


@dataclass(frozen=True)
class _Column:
    """A field of a data line: its name and its 0-based half-open columns (1.00 on)."""

    name: str
    start: int
    stop: int
    required: bool = True


ESTIMATE_COLUMNS = (
    _Column("INDEX", 1, 6),
    _Column("TYPE", 7, 13),
    _Column("CODE", 14, 18),
    _Column("PT", 19, 21, required=False),
    _Column("SOLN", 22, 26, required=False),
    _Column("REF_EPOCH", 27, 39),
    _Column("UNIT", 40, 44, required=False),
    _Column("S", 45, 46, required=False),
    _Column("VALUE", 47, 68),
    _Column("STD_DEV", 69, 80, required=False),
)

EPOCHS_COLUMNS = (
    _Column("CODE", 1, 5, required=False),
    _Column("PT", 6, 8, required=False),
    _Column("SOLN", 9, 13, required=False),
    _Column("T", 14, 15, required=False),
    _Column("DATA_START", 16, 28),
    _Column("DATA_END", 29, 41),
    _Column("MEAN_EPOCH", 42, 54),
)

_CELLS = ((13, 34), (35, 56), (57, 78))
"""Columns of the three values of a MATRIX_ESTIMATE line (1.00 on)."""


class FastParseError(ValueError):
    """The vectorised parse of a matrix met what it does not handle (numpy's own
    conversions raise ValueError too): the line-by-line parse then names the bad field."""


@dataclass(frozen=True)
class Layout:
    """How one version's data lines are cut into fields: by column or by blanks."""

    version: str

    @property
    def fixed_columns(self) -> bool:
        """SINEX 1.00 made the format "strictly fixed"; 0.05 fixed only the order."""
        return not self.version.startswith("0.")

    def fields(
        self, text: str, columns: tuple[_Column, ...], path: str, line: int, block: str
    ) -> dict[str, str]:
        """The fields of one data line by name, as text (not stripped in fixed columns)."""
        if self.fixed_columns:
            out = {}
            for c in columns:
                if c.required and len(text) < c.stop and not text[c.start :].strip():
                    raise file_error(
                        path,
                        "the line ends before this field.",
                        line=line,
                        block=block,
                        field=c.name,
                    )
                out[c.name] = text[c.start : c.stop]
            return out
        tokens = text.split()
        if len(tokens) != len(columns):
            names = " ".join(c.name for c in columns)
            missing = columns[len(tokens)].name if len(tokens) < len(columns) else columns[-1].name
            raise file_error(
                path,
                f"SINEX {self.version} lines of this block hold {len(columns)} blank-separated "
                f"fields ({names}); this one has {len(tokens)}.",
                line=line,
                block=block,
                field=missing,
            )
        return {c.name: t for c, t in zip(columns, tokens, strict=True)}

    def unit(self, text: str) -> str:
        """The unit as 1.00 spells it (0.05 writes ``M`` for metres)."""
        return text.strip() if self.fixed_columns else text.strip().lower()

    def matrix_line(self, text: str) -> tuple[str, str, list[str]]:
        """PARA1, PARA2 and the three value cells of a matrix line ('' where empty)."""
        if self.fixed_columns:
            return text[1:6], text[7:12], [text[a:b] for a, b in _CELLS]
        tokens = [*text.split(), "", "", "", "", ""]
        return tokens[0], tokens[1], tokens[2:5]

    def matrix_columns(
        self, data: list[str]
    ) -> tuple[NDArray[np.int64], NDArray[np.int64], list[NDArray[Any]]]:
        """PARA1, PARA2 and the three value cells of every line, vectorised;
        :class:`FastParseError` if odd."""
        if self.fixed_columns:
            width = 78
            raw = "".join([text[:width].ljust(width) for text in data]).encode("ascii")
            grid = np.frombuffer(raw, dtype=np.uint8).reshape(len(data), width)
            row = np.ascontiguousarray(grid[:, 1:6]).view("S5").ravel().astype(np.int64)
            col = np.ascontiguousarray(grid[:, 7:12]).view("S5").ravel().astype(np.int64)
            cells = [
                np.char.strip(np.ascontiguousarray(grid[:, a:b]).view(f"S{b - a}").ravel())
                for a, b in _CELLS
            ]
            return row, col, cells
        tokens = [text.split() for text in data]
        if any(not 3 <= len(t) <= 5 for t in tokens):
            raise FastParseError("a matrix line without 1-3 values")
        table = np.array([t + [""] * (5 - len(t)) for t in tokens])
        return table[:, 0].astype(np.int64), table[:, 1].astype(np.int64), list(table[:, 2:].T)


def layout_of(version: str, path: str) -> Layout:
    """The layout of a file of SINEX ``version`` (its header's): blank-separated fields for
    0.05, the fixed columns of 1.00 on; a file error naming ``path`` for any other."""
    if not _VERSION_RE.fullmatch(version):
        raise file_error(
            path,
            f"unsupported SINEX version {version!r} (this reader reads 0.04, 0.05, 1.xx and 2.xx).",
            line=1,
        )
    return Layout(version)


@dataclass(frozen=True)
class Block:
    """One +NAME ... -NAME block: iterating gives (line number, text) of its data lines."""

    opened_at: int  # 1-based line of +NAME
    header: str
    lines: list[str]  # the whole file
    start: int  # index of the first line after +NAME
    stop: int  # index of the -NAME line

    def __iter__(self) -> Iterator[tuple[int, str]]:
        for i in range(self.start, self.stop):
            text = self.lines[i]
            if text[:1] != "*" and text.strip():
                yield i + 1, text

    def data_lines(self) -> list[str]:
        """The data lines (comments and blank lines dropped), without numbers."""
        return [t for t in self.lines[self.start : self.stop] if t[:1] == " " and t.strip()]


def parse_sinex_epoch(
    text: str,
    path: str | Path = "",
    line: int | None = None,
    field: str = "epoch",
    block: str | None = None,
) -> float | None:
    """Decimal year of a SINEX epoch; ``None`` for ``00:000:00000``.

    Examples
    --------
    >>> parse_sinex_epoch("24:001:00000"), parse_sinex_epoch("1997:365:43200")
    (2024.0, 1997.9986301369863)
    >>> parse_sinex_epoch("00:000:00000") is None
    True
    """
    t = text.strip()
    m = _EPOCH_RE.match(t)
    if not m:
        raise file_error(
            path, f"expected an epoch YY:DDD:SSSSS, got {t!r}.", line=line, block=block, field=field
        )
    yy, doy, sec = int(m.group(1)), int(m.group(2)), int(m.group(3))
    if len(m.group(1)) == 2:
        if yy == 0 and doy == 0 and sec == 0:
            return None
        yy += 2000 if yy <= 50 else 1900
    if not (1 <= doy <= 366 and sec <= 86400):
        raise file_error(
            path,
            f"day of year or seconds out of range in {t!r}.",
            line=line,
            block=block,
            field=field,
        )
    return from_year_doy_seconds(yy, doy, sec)


def format_sinex_epoch(year: float | None) -> str:
    """``YY:DDD:SSSSS`` of a decimal year, to the nearest second (``00:000:00000`` for ``None``).

    Examples
    --------
    >>> format_sinex_epoch(parse_sinex_epoch("97:288:00000"))
    '97:288:00000'
    """
    if year is None or not np.isfinite(year):
        return "00:000:00000"
    whole = int(year // 1)
    length = (to_datetime(whole + 1.0) - to_datetime(float(whole))).total_seconds()
    seconds = round((year - whole) * length)
    if seconds >= length:  # rounds up into the next year
        whole, seconds = whole + 1, 0
    doy, sec = divmod(seconds, 86400)
    return f"{whole % 100:02d}:{doy + 1:03d}:{sec:05d}"
