"""``SOLUTION/MATRIX_ESTIMATE`` blocks: COVA, CORR and INFO in L or U storage, parsed
vectorised with a line-by-line fallback that names the bad line and field."""

from __future__ import annotations

import numpy as np

from geodesy._typing import FloatArray
from geodesy.io._common import file_error, parse_float
from geodesy.io.sinex.layout import Block, FastParseError, Layout


def covariance_of_correlations(M: FloatArray) -> FloatArray:
    """Covariance of a SINEX ``CORR`` matrix (standard deviations on its diagonal)."""
    d = np.diag(M).copy()
    R = M.copy()
    np.fill_diagonal(R, 1.0)
    return d[:, None] * R * d[None, :]


def parse_matrix(
    blocks: dict[str, Block],
    name: str,
    p: int,
    layout: Layout,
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


def _matrix_fast(data: list[str], p: int, storage: str, layout: Layout) -> FloatArray:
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
            raise FastParseError("index out of range")
        if (storage == "L" and np.any(c > r)) or (storage == "U" and np.any(c < r)):
            raise FastParseError("wrong triangle")
        values = cell[used].astype(float)
        if not np.all(np.isfinite(values)):
            raise FastParseError("non-finite value")
        M[r - 1, c - 1] = values
    return M


def _matrix_checked(
    data: list[tuple[int, str]], p: int, storage: str, layout: Layout, path: str, block: str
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
