"""Reading a SINEX file into a :class:`SinexSolution`: header, blocks, estimates, sites,
epochs, statistics and the covariance (:mod:`.layout` gives the columns)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from geodesy._typing import FloatArray
from geodesy.io._common import file_error, parse_float, read_text_lines
from geodesy.io.sinex.layout import (
    EPOCHS_COLUMNS,
    ESTIMATE_COLUMNS,
    POSITION,
    VELOCITY,
    Block,
    Layout,
    layout_of,
    parse_sinex_epoch,
)
from geodesy.io.sinex.matrix import parse_matrix

STD_DEV_RTOL = 1e-3
"""Relative disagreement between STD_DEV and sqrt(diag(cov)) that is reported
(the files print STD_DEV to 6 significant digits)."""

_UNITS = {"STA": "m", "VEL": "m/y"}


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


def read_sinex(path: str | Path) -> SinexSolution:
    """Parse a SINEX file.

    Raises
    ------
    StationFileError
        Not a SINEX 1.x/2.x file, truncated, a block without its end, a
        malformed field, matrix indices out of range, wrong storage triangle,
        duplicate parameters, units other than m and m/y. The message names
        file, line, block and field.

    See Also
    --------
    geodesy.io.sinex_stations
        The stations of the solution at an epoch.
    geodesy.io.write_sinex
        Writing a solution.
    """
    lines = read_text_lines(path)
    name = str(path)
    if not lines or not lines[0].startswith("%=SNX"):
        raise file_error(name, "not a SINEX file (the first line must start with '%=SNX').", line=1)
    header_line = lines[0]
    version = header_line[6:10].strip()
    layout = layout_of(version, name)
    header = _parse_header(header_line, name)
    blocks = _split_blocks(lines, name)

    estimates = _parse_estimates(blocks.get("SOLUTION/ESTIMATE"), layout, name)
    if estimates is None:
        raise file_error(name, "no SOLUTION/ESTIMATE block.")
    apriori = _parse_estimates(blocks.get("SOLUTION/APRIORI"), layout, name) or []
    statistics = _parse_statistics(blocks.get("SOLUTION/STATISTICS"), name)
    p = len(estimates)
    covariance, matrix_form = parse_matrix(blocks, "SOLUTION/MATRIX_ESTIMATE", p, layout, name)
    apriori_matrix, apriori_form = parse_matrix(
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


def _split_blocks(lines: list[str], path: str) -> dict[str, Block]:
    """Blocks by name; checks that every +NAME has its -NAME and the file ends with %ENDSNX.

    Only the marker lines (+, -, %) are visited in Python, so that a matrix block of
    a million elements costs nothing here.
    """
    blocks: dict[str, Block] = {}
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
        blocks[current] = Block(opened + 1, lines[opened], lines, opened + 1, i)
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


def _parse_estimates(block: Block | None, layout: Layout, path: str) -> list[Estimate] | None:
    """SOLUTION/ESTIMATE or SOLUTION/APRIORI (the same fields); ``None`` without the block."""
    if block is None:
        return None
    name = block.header[1:].split()[0]
    out: list[Estimate] = []
    seen: dict[tuple[str, str, str, str], int] = {}
    for number, text in block:
        f = layout.fields(text, ESTIMATE_COLUMNS, path, number, name)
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
        if ptype in POSITION + VELOCITY and unit != _UNITS[kind]:
            raise file_error(
                path,
                f"{ptype} in unit {unit!r}; expected {_UNITS[kind]!r}.",
                line=number,
                block=name,
                field="UNIT",
            )
        key = (ptype, code, pt, soln)
        if ptype in POSITION + VELOCITY and key in seen:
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


def _parse_statistics(block: Block | None, path: str) -> dict[str, float]:
    out: dict[str, float] = {}
    if block is None:
        return out
    for number, text in block:
        label = text[1:31].strip()
        if not label:
            continue
        out[label] = parse_float(text[31:], path, number, label, "SOLUTION/STATISTICS")
    return out


def _parse_sites(block: Block | None) -> dict[tuple[str, str], dict[str, str]]:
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
    block: Block | None, layout: Layout, path: str
) -> dict[tuple[str, str, str], tuple[float | None, float | None, float | None]]:
    out: dict[tuple[str, str, str], tuple[float | None, float | None, float | None]] = {}
    if block is None:
        return out
    name = "SOLUTION/EPOCHS"
    for number, text in block:
        f = layout.fields(text, EPOCHS_COLUMNS, path, number, name)
        key = (f["CODE"].strip(), f["PT"].strip(), f["SOLN"].strip())
        out[key] = tuple(  # type: ignore[assignment]
            parse_sinex_epoch(f[label], path, number, label, name)
            for label in ("DATA_START", "DATA_END", "MEAN_EPOCH")
        )
    return out


def _parse_frame(block: Block | None) -> str | None:
    if block is None:
        return None
    for _, text in block:
        if text[1:19].strip().upper() == "REFERENCE FRAME":
            return text[20:].strip() or None
    return None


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
