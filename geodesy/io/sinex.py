"""SINEX 0.05, 1.x and 2.x solutions: station coordinates, velocities, full covariance.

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
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from geodesy._typing import FloatArray
from geodesy.covariance import blocks_of
from geodesy.epochs import EpochLike, from_year_doy_seconds, parse_epoch, to_datetime
from geodesy.exceptions import StationFileError, StationIdError
from geodesy.io._common import checked_covariances, file_error, parse_float, read_text_lines
from geodesy.stations import StationSet

STD_DEV_RTOL = 1e-3
"""Relative disagreement between STD_DEV and sqrt(diag(cov)) that is reported
(the files print STD_DEV to 6 significant digits)."""
_POSITION = ("STAX", "STAY", "STAZ")
_VELOCITY = ("VELX", "VELY", "VELZ")
_UNITS = {"STA": "m", "VEL": "m/y"}
_EPOCH_RE = re.compile(r"^(\d{2}|\d{4}):(\d{3}):(\d{5})$")
_VERSION_RE = re.compile(r"0\.0[45]|[12]\.\d\d")


@dataclass(frozen=True)
class _Column:
    """A field of a data line: its name and its 0-based half-open columns (1.00 on)."""

    name: str
    start: int
    stop: int
    required: bool = True


_ESTIMATE_COLUMNS = (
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
_EPOCHS_COLUMNS = (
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


def covariance_of_correlations(M: FloatArray) -> FloatArray:
    """Covariance of a SINEX ``CORR`` matrix (standard deviations on its diagonal)."""
    d = np.diag(M).copy()
    R = M.copy()
    np.fill_diagonal(R, 1.0)
    return d[:, None] * R * d[None, :]


class _FastParseError(ValueError):
    """The vectorised parse of a matrix met what it does not handle (numpy's own
    conversions raise ValueError too): the line-by-line parse then names the bad field."""


@dataclass(frozen=True)
class _Layout:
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
        :class:`_FastParseError` if odd."""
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
            raise _FastParseError("a matrix line without 1-3 values")
        table = np.array([t + [""] * (5 - len(t)) for t in tokens])
        return table[:, 0].astype(np.int64), table[:, 1].astype(np.int64), list(table[:, 2:].T)


def _layout_of(version: str, path: str) -> _Layout:
    if not _VERSION_RE.fullmatch(version):
        raise file_error(
            path,
            f"unsupported SINEX version {version!r} (this reader reads 0.04, 0.05, 1.xx and 2.xx).",
            line=1,
        )
    return _Layout(version)


@dataclass(frozen=True)
class Estimate:
    """One line of SOLUTION/ESTIMATE (values in m or m/y)."""

    index: int
    type: str
    code: str
    pt: str
    soln: str
    ref_epoch: float | None
    unit: str
    constraint: str
    value: float
    std_dev: float
    line: int


@dataclass(frozen=True)
class SinexSolution:
    """Everything the reader took from a SINEX file.

    Attributes
    ----------
    path : str
    version : str
        Format version from the header line (``"2.02"``).
    header : dict
        Agency, creation epoch, data start/end (decimal years), technique,
        number of estimates, constraint code, content codes.
    estimates : tuple of Estimate
        SOLUTION/ESTIMATE in file order.
    covariance : (p, p) ndarray or None
        Covariance of all estimates (units of the estimates squared), in
        ESTIMATE index order; ``None`` without a MATRIX_ESTIMATE block.
    matrix_form : str or None
        ``"L COVA"``, ``"U CORR"``, ... as written in the file.
    statistics : dict
        SOLUTION/STATISTICS (label -> value).
    sites : dict
        SITE/ID: (CODE, PT) -> {"domes", "description"}.
    epochs : dict
        SOLUTION/EPOCHS: (CODE, PT, SOLN) -> (start, end, mean) decimal years or None.
    frame : str or None
        ``REFERENCE FRAME`` of FILE/REFERENCE, if the file names one.
    warnings : tuple of str
        STD_DEV/covariance mismatches and similar findings.
    apriori : tuple of Estimate
        SOLUTION/APRIORI (the values the solution was linearised at and its
        constraints pull towards), in ESTIMATE index order; empty without the block.
    apriori_matrix : (p, p) ndarray or None
        SOLUTION/MATRIX_APRIORI as written (covariance, correlation or normal
        matrix of the constraints, see ``apriori_form``); zero for unconstrained
        parameters. :func:`geodesy.io.sinex_constraints.remove_constraints` uses both.
    apriori_form : str or None
        ``"L COVA"``, ... of MATRIX_APRIORI.
    """

    path: str
    version: str
    header: dict[str, Any]
    estimates: tuple[Estimate, ...]
    covariance: FloatArray | None
    matrix_form: str | None
    statistics: dict[str, float]
    sites: dict[tuple[str, str], dict[str, str]]
    epochs: dict[tuple[str, str, str], tuple[float | None, float | None, float | None]]
    frame: str | None
    warnings: tuple[str, ...] = field(default=())
    apriori: tuple[Estimate, ...] = field(default=())
    apriori_matrix: FloatArray | None = None
    apriori_form: str | None = None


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


def read_sinex(path: str | Path) -> SinexSolution:
    """Parse a SINEX file.

    Raises
    ------
    StationFileError
        Not a SINEX 1.x/2.x file, truncated, a block without its end, a
        malformed field, matrix indices out of range, wrong storage triangle,
        duplicate parameters, units other than m and m/y. The message names
        file, line, block and field.
    """
    lines = read_text_lines(path)
    name = str(path)
    if not lines or not lines[0].startswith("%=SNX"):
        raise file_error(name, "not a SINEX file (the first line must start with '%=SNX').", line=1)
    header_line = lines[0]
    version = header_line[6:10].strip()
    layout = _layout_of(version, name)
    header = _parse_header(header_line, name)
    blocks = _split_blocks(lines, name)

    estimates = _parse_estimates(blocks.get("SOLUTION/ESTIMATE"), layout, name)
    if estimates is None:
        raise file_error(name, "no SOLUTION/ESTIMATE block.")
    apriori = _parse_estimates(blocks.get("SOLUTION/APRIORI"), layout, name) or []
    statistics = _parse_statistics(blocks.get("SOLUTION/STATISTICS"), name)
    p = len(estimates)
    covariance, matrix_form = _parse_matrix(blocks, "SOLUTION/MATRIX_ESTIMATE", p, layout, name)
    apriori_matrix, apriori_form = _parse_matrix(
        blocks, "SOLUTION/MATRIX_APRIORI", p, layout, name, as_covariance=False
    )
    warnings = _check_std_dev(estimates, covariance)
    if header["n_estimates"] != len(estimates):
        warnings.insert(
            0,
            f"line 1: the header announces {header['n_estimates']} estimates, "
            f"SOLUTION/ESTIMATE has {len(estimates)}.",
        )
    return SinexSolution(
        path=name,
        version=version,
        header=header,
        estimates=tuple(estimates),
        covariance=covariance,
        matrix_form=matrix_form,
        statistics=statistics,
        sites=_parse_sites(blocks.get("SITE/ID")),
        epochs=_parse_epochs(blocks.get("SOLUTION/EPOCHS"), layout, name),
        frame=_parse_frame(blocks.get("FILE/REFERENCE")),
        warnings=tuple(warnings),
        apriori=tuple(apriori),
        apriori_matrix=apriori_matrix,
        apriori_form=apriori_form,
    )


@dataclass(frozen=True)
class _Block:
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


def _parse_header(line: str, path: str) -> dict[str, Any]:
    f = line.split()
    if len(f) < 9:
        raise file_error(path, "the header line has fewer than 9 fields.", line=1)
    try:
        n_estimates = int(f[8])
    except ValueError:
        raise file_error(
            path,
            f"expected the number of estimates, got {f[8]!r}.",
            line=1,
            field="NUMBER OF ESTIMATES",
        ) from None
    return {
        "agency": f[2],
        "created": parse_sinex_epoch(f[3], path, 1, "CREATION TIME"),
        "data_agency": f[4],
        "start": parse_sinex_epoch(f[5], path, 1, "DATA START"),
        "end": parse_sinex_epoch(f[6], path, 1, "DATA END"),
        "technique": f[7],
        "n_estimates": n_estimates,
        "constraint": f[9] if len(f) > 9 else "",
        "contents": " ".join(f[10:]),
    }


def _split_blocks(lines: list[str], path: str) -> dict[str, _Block]:
    """Blocks by name; checks that every +NAME has its -NAME and the file ends with %ENDSNX.

    Only the marker lines (+, -, %) are visited in Python, so that a matrix block of
    a million elements costs nothing here.
    """
    blocks: dict[str, _Block] = {}
    markers = [i for i, t in enumerate(lines) if i > 0 and t[:1] in "+-%" and t]
    current: str | None = None
    opened = 0
    previous_end = 1
    for i in markers:
        text, number = lines[i], i + 1
        if current is None:
            _no_stray_data(lines, previous_end, i, path)
        if text.startswith("%"):
            if not text.startswith("%ENDSNX"):
                continue
            if current is not None:
                raise file_error(
                    path,
                    f"block +{current} opened at line {opened + 1} has no "
                    f"-{current} before %ENDSNX.",
                    line=number,
                )
            return blocks
        name = (text[1:].split() or [""])[0]
        if text.startswith("+"):
            if current is not None:
                raise file_error(
                    path,
                    f"block +{name} opens inside +{current} (opened at line {opened + 1}).",
                    line=number,
                )
            if not name:
                raise file_error(path, "a '+' line without a block name.", line=number)
            if name in blocks:
                raise file_error(path, f"block +{name} appears twice.", line=number)
            current, opened = name, i
            continue
        if name != current:
            raise file_error(
                path,
                f"-{name} closes a block that is not open (open: {current or 'none'}).",
                line=number,
            )
        blocks[current] = _Block(opened + 1, lines[opened], lines, opened + 1, i)
        current, previous_end = None, i + 1
    if current is not None:
        raise file_error(
            path,
            f"file ends inside block +{current} (opened at line {opened + 1}): truncated?",
            line=len(lines),
        )
    raise file_error(path, "no %ENDSNX line: the file is truncated.", line=len(lines))


def _no_stray_data(lines: list[str], start: int, stop: int, path: str) -> None:
    for i in range(start, stop):
        text = lines[i]
        if text[:1] != "*" and text.strip():
            raise file_error(path, "data line outside any block.", line=i + 1)


def _parse_estimates(block: _Block | None, layout: _Layout, path: str) -> list[Estimate] | None:
    """SOLUTION/ESTIMATE or SOLUTION/APRIORI (the same fields); ``None`` without the block."""
    if block is None:
        return None
    name = block.header[1:].split()[0]
    out: list[Estimate] = []
    seen: dict[tuple[str, str, str, str], int] = {}
    for number, text in block:
        f = layout.fields(text, _ESTIMATE_COLUMNS, path, number, name)
        try:
            index = int(f["INDEX"])
        except ValueError:
            raise file_error(
                path,
                f"expected an integer, got {f['INDEX'].strip()!r}.",
                line=number,
                block=name,
                field="INDEX",
            ) from None
        ptype, code = f["TYPE"].strip(), f["CODE"].strip()
        pt, soln = f["PT"].strip(), f["SOLN"].strip()
        ref = parse_sinex_epoch(f["REF_EPOCH"], path, number, "REF_EPOCH", name)
        unit = layout.unit(f["UNIT"])
        value = parse_float(f["VALUE"], path, number, "VALUE", name)
        std_text = f["STD_DEV"]
        std = parse_float(std_text, path, number, "STD_DEV", name) if std_text.strip() else 0.0
        if index != len(out) + 1:
            raise file_error(
                path,
                f"INDEX {index} out of sequence (expected {len(out) + 1}).",
                line=number,
                block=name,
                field="INDEX",
            )
        kind = ptype[:3]
        if ptype in _POSITION + _VELOCITY and unit != _UNITS[kind]:
            raise file_error(
                path,
                f"{ptype} in unit {unit!r}; expected {_UNITS[kind]!r}.",
                line=number,
                block=name,
                field="UNIT",
            )
        key = (ptype, code, pt, soln)
        if ptype in _POSITION + _VELOCITY and key in seen:
            raise file_error(
                path,
                f"duplicate parameter {ptype} {code} {pt} {soln} (first at line {seen[key]}).",
                line=number,
                block=name,
                field="TYPE",
            )
        seen[key] = number
        out.append(
            Estimate(index, ptype, code, pt, soln, ref, unit, f["S"].strip(), value, std, number)
        )
    return out


def _parse_statistics(block: _Block | None, path: str) -> dict[str, float]:
    out: dict[str, float] = {}
    if block is None:
        return out
    for number, text in block:
        label = text[1:31].strip()
        if not label:
            continue
        out[label] = parse_float(text[31:], path, number, label, "SOLUTION/STATISTICS")
    return out


def _parse_sites(block: _Block | None) -> dict[tuple[str, str], dict[str, str]]:
    out: dict[tuple[str, str], dict[str, str]] = {}
    if block is None:
        return out
    for _, text in block:
        out[(text[1:5].strip(), text[6:8].strip())] = {
            "domes": text[9:18].strip(),
            "description": text[21:43].strip(),
        }
    return out


def _parse_epochs(
    block: _Block | None, layout: _Layout, path: str
) -> dict[tuple[str, str, str], tuple[float | None, float | None, float | None]]:
    out: dict[tuple[str, str, str], tuple[float | None, float | None, float | None]] = {}
    if block is None:
        return out
    name = "SOLUTION/EPOCHS"
    for number, text in block:
        f = layout.fields(text, _EPOCHS_COLUMNS, path, number, name)
        key = (f["CODE"].strip(), f["PT"].strip(), f["SOLN"].strip())
        out[key] = tuple(  # type: ignore[assignment]
            parse_sinex_epoch(f[label], path, number, label, name)
            for label in ("DATA_START", "DATA_END", "MEAN_EPOCH")
        )
    return out


def _parse_frame(block: _Block | None) -> str | None:
    if block is None:
        return None
    for _, text in block:
        if text[1:19].strip().upper() == "REFERENCE FRAME":
            return text[20:].strip() or None
    return None


def _parse_matrix(
    blocks: dict[str, _Block],
    name: str,
    p: int,
    layout: _Layout,
    path: str,
    *,
    as_covariance: bool = True,
) -> tuple[FloatArray | None, str | None]:
    """MATRIX_ESTIMATE as a covariance, or MATRIX_APRIORI as written (``as_covariance=False``)."""
    matrix = blocks.get(name)
    if matrix is None:
        return None, None
    opened_at, header_text = matrix.opened_at, matrix.header
    parts = header_text[1:].split()
    if len(parts) < 3 or parts[1] not in ("L", "U") or parts[2] not in ("COVA", "CORR", "INFO"):
        raise file_error(
            path,
            f"expected '+{name} {{L|U}} {{COVA|CORR|INFO}}'.",
            line=opened_at,
            block=name,
        )
    storage, kind = parts[1], parts[2]
    block = f"{name} {storage} {kind}"
    try:
        M = _matrix_fast(matrix.data_lines(), p, storage, layout)
    except ValueError:
        M = _matrix_checked(list(matrix), p, storage, layout, path, block)  # names the bad field
    M = np.tril(M) + np.tril(M, -1).T if storage == "L" else np.triu(M) + np.triu(M, 1).T
    if not as_covariance:
        return M, f"{storage} {kind}"
    if kind == "CORR":
        M = covariance_of_correlations(M)
    elif kind == "INFO":
        try:
            L = np.linalg.cholesky(M)
        except np.linalg.LinAlgError:
            raise file_error(
                path,
                "the normal matrix (INFO) is not positive definite and cannot be inverted.",
                line=opened_at,
                block=block,
            ) from None
        Linv = np.linalg.solve(L, np.eye(p))
        M = Linv.T @ Linv
    return M, f"{storage} {kind}"


def _matrix_fast(data: list[str], p: int, storage: str, layout: _Layout) -> FloatArray:
    """Vectorised parse of the matrix lines; ValueError on anything unexpected."""
    M = np.zeros((p, p))
    if not data:
        return M
    row, col, cells = layout.matrix_columns(data)
    for k, cell in enumerate(cells):
        used = cell != cell.dtype.type()  # b"" or ""
        c = col[used] + k
        r = row[used]
        if r.size == 0:
            continue
        if r.min() < 1 or r.max() > p or c.min() < 1 or c.max() > p:
            raise _FastParseError("index out of range")
        if (storage == "L" and np.any(c > r)) or (storage == "U" and np.any(c < r)):
            raise _FastParseError("wrong triangle")
        values = cell[used].astype(float)
        if not np.all(np.isfinite(values)):
            raise _FastParseError("non-finite value")
        M[r - 1, c - 1] = values
    return M


def _matrix_checked(
    data: list[tuple[int, str]], p: int, storage: str, layout: _Layout, path: str, block: str
) -> FloatArray:
    """Line-by-line parse that names the first bad line and field."""
    M = np.zeros((p, p))
    for number, text in data:
        row_text, col_text, cells = layout.matrix_line(text)
        try:
            row = int(row_text)
            col = int(col_text)
        except (TypeError, ValueError):
            raise file_error(
                path,
                "expected integer PARA1 and PARA2.",
                line=number,
                block=block,
                field="PARA1/PARA2",
            ) from None
        if not layout.fixed_columns and len(text.split()) > 5:
            raise file_error(
                path,
                "more than three values on a matrix line.",
                line=number,
                block=block,
                field="PARA2+2",
            )
        for k, cell in enumerate(cells):
            if not cell.strip():
                continue
            c = col + k
            if not (1 <= row <= p and 1 <= c <= p):
                raise file_error(
                    path,
                    f"matrix index ({row}, {c}) outside 1..{p} (the number of estimates).",
                    line=number,
                    block=block,
                    field=f"PARA2+{k}",
                )
            if (storage == "L" and c > row) or (storage == "U" and c < row):
                raise file_error(
                    path,
                    f"element ({row}, {c}) is not in the {storage} triangle.",
                    line=number,
                    block=block,
                    field=f"PARA2+{k}",
                )
            M[row - 1, c - 1] = parse_float(cell, path, number, f"PARA2+{k}", block)
    return M


def _check_std_dev(estimates: list[Estimate], cov: FloatArray | None) -> list[str]:
    if cov is None:
        return []
    out = []
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    for e in estimates:
        printed, computed = e.std_dev, sd[e.index - 1]
        if printed > 0 and abs(printed - computed) > STD_DEV_RTOL * printed:
            out.append(
                f"line {e.line}: STD_DEV {printed:.6g} of {e.type} {e.code} differs from "
                f"sqrt(covariance) {computed:.6g}."
            )
    return out


def sinex_stations(
    solution: SinexSolution, *, epoch: EpochLike | None = None, frame: str | None = None
) -> StationSet:
    """The station coordinates of a SINEX solution as a :class:`StationSet`.

    Parameters
    ----------
    solution : SinexSolution
    epoch : float or str, optional
        Epoch of interest (decimal year or ISO date). Chooses, for a site with
        several solution numbers, the segment whose SOLUTION/EPOCHS interval
        contains it, and, when the file carries velocities, propagates positions
        and covariance to it. Default: the middle of the file's data span,
        without propagation.
    frame : str, optional
        Frame to assume when the file names none; must agree with a frame the
        file names.

    Raises
    ------
    StationFileError
        A site with only some of X/Y/Z, no segment valid at the epoch, zero or
        indefinite covariance blocks.
    """
    path = solution.path
    est = solution.estimates
    header = solution.header
    target = parse_epoch(epoch) if epoch is not None else None
    choose_at = target
    if choose_at is None and header["start"] is not None and header["end"] is not None:
        choose_at = 0.5 * (header["start"] + header["end"])
    notes = list(solution.warnings)

    by_site: dict[tuple[str, str, str], dict[str, Estimate]] = {}
    for e in est:
        if e.type in _POSITION + _VELOCITY:
            by_site.setdefault((e.code, e.pt, e.soln), {})[e.type] = e
    sites: dict[tuple[str, str], list[str]] = {}
    for (code, pt, soln), params in by_site.items():
        missing = [t for t in _POSITION if t not in params]
        if missing:
            first = next(iter(params.values()))
            raise file_error(
                path,
                f"site {code} {pt} SOLN {soln} has {sorted(params)} but not {missing}.",
                line=first.line,
                block="SOLUTION/ESTIMATE",
            )
        has_vel = [t for t in _VELOCITY if t in params]
        if has_vel and len(has_vel) != 3:
            raise file_error(
                path,
                f"site {code} {pt} SOLN {soln} has only {has_vel} of the velocities.",
                line=params[has_vel[0]].line,
                block="SOLUTION/ESTIMATE",
            )
        sites.setdefault((code, pt), []).append(soln)

    chosen: list[tuple[str, str, str]] = []
    for (code, pt), solns in sites.items():
        if len(solns) == 1:
            chosen.append((code, pt, solns[0]))
            continue
        valid = [s for s in solns if _valid_at(solution.epochs.get((code, pt, s)), choose_at)]
        if len(valid) != 1:
            raise file_error(
                path,
                f"site {code} {pt} has solutions {solns}; "
                f"{len(valid)} of them are valid at epoch {choose_at} (from "
                "SOLUTION/EPOCHS): give an epoch inside one segment.",
                block="SOLUTION/EPOCHS",
            )
        chosen.append((code, pt, valid[0]))
        notes.append(
            f"{code} {pt}: solution number {valid[0]} taken (valid at {choose_at:.4f}; "
            f"segments {solns})."
        )

    codes = [c for c, _, _ in chosen]
    ids = tuple(c if codes.count(c) == 1 else f"{c}:{pt}" for c, pt, _ in chosen)
    pos_index = np.array([[by_site[k][t].index - 1 for t in _POSITION] for k in chosen])
    values = np.array([e.value for e in est])
    xyz = values[pos_index]
    ref_epochs = np.array(
        [
            np.nan if by_site[k]["STAX"].ref_epoch is None else by_site[k]["STAX"].ref_epoch
            for k in chosen
        ]
    )
    n = len(chosen)
    if solution.covariance is None:
        sd = np.array([e.std_dev for e in est])[pos_index]
        full = None
        cov = sd[:, :, None] ** 2 * np.eye(3)
        notes.append("no MATRIX_ESTIMATE block: covariance from STD_DEV only (no correlations).")
    else:
        rows = pos_index.ravel()
        full = solution.covariance[np.ix_(rows, rows)]
        all_velocities = all("VELX" in by_site[k] for k in chosen)
        epochs_out = ref_epochs
        if target is not None and all_velocities:
            vel_index = np.array([[by_site[k][t].index - 1 for t in _VELOCITY] for k in chosen])
            dt = np.repeat(target - ref_epochs, 3)
            vrows = vel_index.ravel()
            C = solution.covariance
            Cxv = C[np.ix_(rows, vrows)]
            Cvv = C[np.ix_(vrows, vrows)]
            # x(t) = x0 + v (t - t0): C(t) = Cxx + Cxv D + D Cvx + D Cvv D, D = diag(t - t0)
            full = full + Cxv * dt[None, :] + dt[:, None] * Cxv.T + dt[:, None] * Cvv * dt[None, :]
            xyz = xyz + values[vel_index] * (target - ref_epochs)[:, None]
            epochs_out = np.full(n, target)
            notes.append(
                f"positions and covariance propagated with the velocities to {target:.4f}."
            )
        ref_epochs = epochs_out
        cov = blocks_of(full)
    cov = checked_covariances(cov, ids, path)
    return StationSet(
        ids=ids,
        xyz=xyz,
        cov=cov,
        epochs=ref_epochs,
        full_cov=full,
        frame=_agree_frame(solution.frame, frame, path),
        source=path,
        notes=tuple(notes),
        metadata={
            "format": "sinex",
            "version": solution.version,
            "header": solution.header,
            "statistics": solution.statistics,
            "matrix": solution.matrix_form,
            "solution_numbers": {i: s for i, (_, _, s) in zip(ids, chosen, strict=True)},
            "domes": {
                i: solution.sites.get((c, p), {}).get("domes", "")
                for i, (c, p, _) in zip(ids, chosen, strict=True)
            },
        },
    )


def _valid_at(
    span: tuple[float | None, float | None, float | None] | None, epoch: float | None
) -> bool:
    if span is None or epoch is None:
        return False
    start, end, _ = span
    return (start is None or start <= epoch) and (end is None or epoch <= end)


def _agree_frame(in_file: str | None, given: str | None, path: str) -> str | None:
    if in_file and given:
        from geodesy.frames import normalize_frame

        if normalize_frame(in_file) != normalize_frame(given):
            raise StationFileError(
                f"{path}: the file is in {in_file}, but frame={given!r} was given."
            )
    return in_file or given


def write_sinex(
    stations: StationSet, path: str | Path, *, agency: str = "GDY", comments: Iterable[str] = ()
) -> None:
    """Write station coordinates with their covariance as a SINEX 2.02 file.

    Values are written with 15 significant digits (Fortran E21.14), the covariance as
    ``MATRIX_ESTIMATE L COVA`` (the full matrix when the set has one, else its
    3x3 blocks), epochs as YY:DDD:SSSSS (1-second resolution).
    """
    n = len(stations)
    codes = [s.split(":")[0] for s in stations.ids]
    if any(len(c) > 4 for c in codes) or len(set(codes)) != n:
        raise StationIdError(
            "write_sinex: SINEX site codes are at most 4 characters and unique; "
            f"got {list(stations.ids)[:5]}..."
        )
    epochs = stations.epochs
    known = epochs[np.isfinite(epochs)]
    start = format_sinex_epoch(float(known.min()) if known.size else None)
    end = format_sinex_epoch(float(known.max()) if known.size else None)
    created = start
    out = [f"%=SNX 2.02 {agency:<3} {created} {agency:<3} {start} {end} P {3 * n:05d} 2 S"]
    out += [f"* {c}" for c in comments]
    if stations.frame:
        out += ["+FILE/REFERENCE", f" {'REFERENCE FRAME':<18} {stations.frame}", "-FILE/REFERENCE"]
    out += ["+SITE/ID", "*CODE PT __DOMES__ T _STATION DESCRIPTION__"]
    for code in codes:
        out.append(f" {code:<4}  A {'':9} P {code:<22}")
    out += [
        "-SITE/ID",
        "+SOLUTION/EPOCHS",
        "*CODE PT SOLN T _DATA_START_ __DATA_END__ _MEAN_EPOCH_",
    ]
    for code, t in zip(codes, epochs, strict=True):
        e = format_sinex_epoch(float(t))
        out.append(f" {code:<4}  A    1 P {e} {e} {e}")
    out += [
        "-SOLUTION/EPOCHS",
        "+SOLUTION/ESTIMATE",
        "*INDEX TYPE__ CODE PT SOLN _REF_EPOCH__ UNIT S __ESTIMATED VALUE____ _STD_DEV___",
    ]
    full = stations.full_cov
    if full is None:
        full = np.zeros((3 * n, 3 * n))
        for a in range(n):
            full[3 * a : 3 * a + 3, 3 * a : 3 * a + 3] = stations.cov[a]
    sd = np.sqrt(np.diag(full))
    for a, code in enumerate(codes):
        e = format_sinex_epoch(float(epochs[a]))
        for k, t in enumerate(_POSITION):
            i = 3 * a + k
            out.append(
                f" {i + 1:5d} {t:<6} {code:<4}  A    1 {e} m    2 "
                f"{stations.xyz[a, k]:21.14E} {sd[i]:11.5E}"
            )
    out += [
        "-SOLUTION/ESTIMATE",
        "+SOLUTION/MATRIX_ESTIMATE L COVA",
        "*PARA1 PARA2 ____PARA2+0__________ ____PARA2+1__________ ____PARA2+2__________",
    ]
    for row in range(3 * n):
        for col in range(0, row + 1, 3):
            cells = [full[row, c] for c in range(col, min(col + 3, row + 1))]
            if any(cells):
                out.append(f" {row + 1:5d} {col + 1:5d} " + " ".join(f"{v:21.14E}" for v in cells))
    out += ["-SOLUTION/MATRIX_ESTIMATE L COVA", "%ENDSNX"]
    Path(path).write_text("\n".join(out) + "\n")
