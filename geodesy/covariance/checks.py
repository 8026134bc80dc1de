"""Checks of covariances: symmetric, positive (semi-)definite, finite and bounded blocks
and full matrices, with messages that name the station."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from geodesy import packed
from geodesy._typing import FloatArray
from geodesy.covariance.blocks import blocks_of
from geodesy.exceptions import CovarianceError, InputShapeError
from geodesy.limits import MAX_COORDINATE

SYMMETRY_RTOL = 1e-10
"""Allowed asymmetry ``|C - C^T|`` relative to the largest diagonal element."""


PSD_RTOL = 1e-12
"""Allowed negative eigenvalue relative to the largest one (rounding)."""


MAX_VARIANCE = MAX_COORDINATE**2
"""Largest accepted covariance element (input units squared)."""


SYMMETRY_TILE = 768
"""Rows and columns per tile of the symmetry check of a full matrix (cache-sized)."""


def station_label(index: int, ids: Sequence[str] | None) -> str:
    """``"station 3 ('BUDD')"`` or ``"station 3"``: how messages name a station."""
    if ids is None:
        return f"station {index}"
    return f"station {index} ({ids[index]!r})"


def validate_covariances(
    cov: ArrayLike, n: int, *, name: str, ids: Sequence[str] | None = None, context: str = ""
) -> FloatArray:
    """Check an ``(n, 3, 3)`` stack of covariance blocks and return it as float64.

    Each block must be finite, symmetric and positive semi-definite. A zero block
    is allowed (coordinates taken as error-free); whether the *combined*
    covariance of a station is regular is checked by the estimator.

    Parameters
    ----------
    cov : (n, 3, 3) array_like
        Covariance blocks, m^2.
    n : int
        Expected number of stations.
    name : str
        Argument name used in messages (``"source_cov"``).
    ids : sequence of str, optional
        Station ids, used in messages.
    context : str
        Prefix of messages (the caller's name).

    Returns
    -------
    (n, 3, 3) ndarray

    Raises
    ------
    InputShapeError
        Wrong shape, NaN or inf.
    CovarianceError
        An asymmetric or indefinite block; the message names the station.

    Examples
    --------
    >>> validate_covariances(np.eye(3)[None] * 1e-6, 1, name="cov").shape
    (1, 3, 3)
    """
    return _validated_blocks(cov, n, name=name, ids=ids, context=context)[0]


def _validated_blocks(
    cov: ArrayLike, n: int, *, name: str, ids: Sequence[str] | None, context: str
) -> tuple[FloatArray, FloatArray]:
    """:func:`validate_covariances` and the packed rows (6, n) of the blocks."""
    c = np.asarray(cov, dtype=float)
    if c.shape != (n, 3, 3):
        raise InputShapeError(
            f"{context}Expected `{name}` to have shape ({n}, 3, 3), got {c.shape}."
        )
    codes, rows = defects_and_rows(c)
    if codes.any():
        i = int(np.argmax(codes > 0))
        error = InputShapeError if codes[i] in (NOT_FINITE, TOO_LARGE) else CovarianceError
        raise error(f"{context}`{name}` of {station_label(i, ids)} {defect_text(c[i], codes[i])}.")
    return c, rows


_LOWER = np.array([3, 6, 7])
"""Flat indices (row-major) of ``yx, zx, zy`` in a 3x3 block."""


NOT_FINITE, TOO_LARGE, ASYMMETRIC, INDEFINITE = 1, 2, 3, 4
"""The codes of :func:`block_defects` (0: a valid covariance block)."""


def block_defects(c: FloatArray) -> NDArray[np.int8]:
    """Why each 3x3 block of ``c`` (..., 3, 3) is not a covariance: 0 (it is), or
    :data:`NOT_FINITE`, :data:`TOO_LARGE`, :data:`ASYMMETRIC`, :data:`INDEFINITE`.

    Positive semi-definiteness is checked on all seven principal minors of each
    block, relative to the block's scale (closed form on packed rows,
    :mod:`geodesy.packed`: a stacked eigen-decomposition costs ten times more).
    """
    return defects_and_rows(c)[0]


def defects_and_rows(c: FloatArray) -> tuple[NDArray[np.int8], FloatArray]:
    """:func:`block_defects` and the packed rows (6, ...) of ``c``'s upper triangles, which
    the check computes anyway (the estimators work on them)."""
    codes = np.zeros(c.shape[:-2], dtype=np.int8)
    flat = c.reshape(*c.shape[:-2], 9)
    upper = packed.pack(c)
    lower = packed.moveaxis(flat[..., _LOWER], -1, 0)  # yx, zx, zy
    # finite and within bounds, without temporaries: NaN fails both comparisons
    clean = upper.size == 0 or all(
        bool(part.max() <= MAX_VARIANCE) and bool(part.min() >= -MAX_VARIANCE)
        for part in (upper, lower)
    )
    rows = upper
    if not clean:  # the rare path: find the stations
        finite = np.isfinite(flat).all(axis=-1)
        codes[~finite] = NOT_FINITE
        with np.errstate(invalid="ignore"):
            codes[finite & (np.abs(flat) > MAX_VARIANCE).any(axis=-1)] = TOO_LARGE
        rows = np.where(codes == 0, upper, 0.0)
        lower = np.where(codes == 0, lower, 0.0)
    diagonal = packed.diagonal_scale(rows)
    gap = np.maximum(
        np.maximum(np.abs(rows[1] - lower[0]), np.abs(rows[2] - lower[1])),
        np.abs(rows[4] - lower[2]),
    )
    asymmetric = gap > SYMMETRY_RTOL * diagonal
    indefinite = ~packed.leading_minors_ok(rows, PSD_RTOL)
    if asymmetric.any() or indefinite.any():  # the rare path: code each station
        codes[(codes == 0) & asymmetric] = ASYMMETRIC
        codes[(codes == 0) & indefinite] = INDEFINITE
    return codes, upper


def defect_text(block: FloatArray, code: int) -> str:
    """What :func:`block_defects`' ``code`` says of ``block``, for a message."""
    if code == NOT_FINITE:
        return "holds NaN or inf"
    if code == TOO_LARGE:
        return f"exceeds {MAX_VARIANCE:g} in magnitude"
    if code == ASYMMETRIC:
        gap = float(np.abs(block - block.T).max())
        return f"is not symmetric (max |C - C^T| = {gap:.3g} m^2)"
    smallest = float(np.linalg.eigvalsh(0.5 * (block + block.T))[0])
    return f"is not positive semi-definite (smallest eigenvalue {smallest:.3g} m^2)"


def cholesky_failure(err: np.linalg.LinAlgError, ids: Sequence[str] | None) -> str:
    """Where a Cholesky factorisation of a (3n, 3n) matrix stopped: row and station."""
    digits = "".join(c if c.isdigit() else " " for c in str(err)).split()
    if not digits:
        return str(err)
    row = int(digits[0]) - 1  # LAPACK names the leading minor of order row + 1
    return f"the leading minor ends at row {row} of 3n, {station_label(row // 3, ids)}"


def validate_full_covariance(
    cov: ArrayLike,
    n: int,
    *,
    name: str,
    ids: Sequence[str] | None = None,
    context: str = "",
    symmetric: bool = True,
) -> FloatArray:
    """Check a (3n, 3n) covariance in station order and return it as float64.

    Finite, within :data:`MAX_VARIANCE`, every 3x3 diagonal block as
    :func:`validate_covariances` requires, symmetric, and positive definite (a
    Cholesky factorisation; an all-zero matrix, error-free coordinates, is allowed).
    With ``symmetric=False`` (a cross covariance between two epochs) only the shape,
    the finiteness and the magnitude are checked.

    Raises
    ------
    InputShapeError
        Wrong shape, NaN or inf (naming the station of the first bad row).
    CovarianceError
        An asymmetric or indefinite matrix or block, naming the station.

    Examples
    --------
    >>> validate_full_covariance(np.eye(6) * 1e-6, 2, name="cov").shape
    (6, 6)
    """
    c = np.asarray(cov, dtype=float)
    if c.shape != (3 * n, 3 * n):
        raise InputShapeError(
            f"{context}Expected `{name}` to have shape ({3 * n}, {3 * n}) for {n} stations, "
            f"got {c.shape}."
        )
    for bad, what in (
        (~np.isfinite(c).all(axis=1), "holds NaN or inf"),
        ((np.abs(c) > MAX_VARIANCE).any(axis=1), f"exceeds {MAX_VARIANCE:g} in magnitude"),
    ):
        if bad.any():
            row = int(np.argmax(bad))
            raise InputShapeError(
                f"{context}`{name}` row {row} ({station_label(row // 3, ids)}) {what}."
            )
    if not symmetric:
        return c
    validate_covariances(blocks_of(c), n, name=name, ids=ids, context=context)
    scale = float(np.abs(np.diagonal(c)).max()) if n else 0.0
    for i in range(0, 3 * n, SYMMETRY_TILE):  # tiles: a transposed pass over 3n^2 is slow
        for j in range(i, 3 * n, SYMMETRY_TILE):
            gap = np.abs(
                c[i : i + SYMMETRY_TILE, j : j + SYMMETRY_TILE]
                - c[j : j + SYMMETRY_TILE, i : i + SYMMETRY_TILE].T
            )
            if gap.max(initial=0.0) > SYMMETRY_RTOL * scale:
                row = i + int(np.argmax(gap.max(axis=1)))
                raise CovarianceError(
                    f"{context}`{name}` is not symmetric in row {row} "
                    f"({station_label(row // 3, ids)}): max |C - C^T| = {gap.max():.3g} m^2."
                )
    if scale > 0:
        try:
            scipy.linalg.cholesky(c, lower=True, check_finite=False)
        except np.linalg.LinAlgError as err:
            raise CovarianceError(
                f"{context}`{name}` is not positive definite: {cholesky_failure(err, ids)}."
            ) from None
    return c
