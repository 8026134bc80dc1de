"""Stacks of symmetric 3x3 matrices packed as six contiguous rows.

A stack of per-station blocks ``(..., 3, 3)`` is held as ``(6, ...)``: the rows are the
elements ``xx, xy, xz, yy, yz, zz`` of every block. Elementwise arithmetic on these
rows runs on contiguous memory, where the same arithmetic on ``blocks[..., i, j]``
strides over the stack and numpy's stacked 3x3 products pay a per-matrix overhead:
the closed-form inverse below takes a fifth of the time of the strided form, and the
congruence ``S X S^T`` of a whole stack is one (6, 6) matrix product.

Packing takes the upper triangle: the blocks must be symmetric (validated ones are).
"""

from __future__ import annotations

import numpy as np

from geodesy._typing import BoolArray, FloatArray

PACKED = np.array([0, 1, 2, 4, 5, 8])
"""Flat indices (row-major) of ``xx, xy, xz, yy, yz, zz`` in a 3x3 block."""
UNPACK = np.array([0, 1, 2, 1, 3, 4, 2, 4, 5])
"""The packed row of each of the nine elements of a block (row-major)."""
EXPAND = np.eye(6)[UNPACK]
"""(9, 6): the full row-major block from its packed elements."""
_TINY = 64 * np.finfo(float).eps
"""A leading minor of a block divided by its largest diagonal element at or below this
counts as zero (rounding level)."""


def moveaxis(a: FloatArray, source: int, destination: int) -> FloatArray:
    """``moveaxis(a, source, destination)`` of one axis (a view), without numpy's
    argument normalisation, which costs ten times the move itself: a small estimate makes
    two dozen of these."""
    n = a.ndim
    s = source % n
    order = [i for i in range(n) if i != s]
    order.insert(destination % n, s)
    return a.transpose(order)


def pack(blocks: FloatArray) -> FloatArray:
    """``(6, ...)`` contiguous rows of the symmetric blocks ``(..., 3, 3)``."""
    lead = blocks.shape[:-2]
    return moveaxis(blocks.reshape(*lead, 9), -1, 0)[PACKED]


def unpack(rows: FloatArray) -> FloatArray:
    """The ``(..., 3, 3)`` blocks of packed ``rows`` (6, ...): a new array, laid out as the
    gather from the rows leaves it (the element index slowest in memory; making it
    C-contiguous would cost four times the gather)."""
    return moveaxis(rows, 0, -1)[..., UNPACK].reshape(*rows.shape[1:], 3, 3)


def congruence_matrix(S: FloatArray) -> FloatArray:
    """``K`` (..., 6, 6) with ``pack(S X S^T) = K @ pack(X)`` for every symmetric ``X``, of
    ``S`` (..., 3, 3).

    Row-major, ``(S X S^T)_rs = sum_kl S_rk S_sl X_kl``: the Kronecker product
    ``S (x) S`` restricted to the packed rows and applied to the expanded block.
    """
    lead = S.shape[:-2]
    kron = S[..., :, None, :, None] * S[..., None, :, None, :]  # S (x) S, as np.kron
    return kron.reshape(*lead, 9, 9)[..., PACKED, :] @ EXPAND


def congruence(S: FloatArray, rows: FloatArray) -> FloatArray:
    """Packed ``S X_a S^T`` (6, ..., n) of packed blocks ``rows`` (6, ..., n), one ``S``
    (..., 3, 3) per leading index: one (6, 6) x (6, n) product per ``S``."""
    # (6, ..., n) -> (..., 6, n) and back: views, and no move at all for one problem
    return moveaxis(congruence_matrix(S) @ moveaxis(rows, 0, -2), -2, 0)


def times_vectors(rows: FloatArray, x: FloatArray) -> FloatArray:
    """``X_a x_a`` per station: packed ``rows`` (6, ..., n), ``x`` (..., n, 3) -> (..., n, 3)."""
    xx, xy, xz, yy, yz, zz = rows
    x0, x1, x2 = x[..., 0], x[..., 1], x[..., 2]
    out = np.empty((3, *x.shape[:-1]))
    np.multiply(xx, x0, out=out[0])
    out[0] += xy * x1
    out[0] += xz * x2
    np.multiply(xy, x0, out=out[1])
    out[1] += yy * x1
    out[1] += yz * x2
    np.multiply(xz, x0, out=out[2])
    out[2] += yz * x1
    out[2] += zz * x2
    return moveaxis(out, 0, -1)


def outer_products(x: FloatArray) -> FloatArray:
    """Packed ``x_a x_a^T`` (6, ..., n) of points ``x`` (..., n, 3)."""
    out = np.empty((6, *x.shape[:-1]))
    for row, (i, j) in enumerate(((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))):
        np.multiply(x[..., i], x[..., j], out=out[row])
    return out


def diagonal_scale(rows: FloatArray) -> FloatArray:
    """The largest absolute diagonal element of each packed block (6, ...) -> (...)."""
    return np.maximum(np.maximum(np.abs(rows[0]), np.abs(rows[3])), np.abs(rows[5]))


def inverse(rows: FloatArray) -> tuple[FloatArray, BoolArray]:
    """Closed-form inverses of packed symmetric blocks (6, ...) and the (...,) mask of the
    blocks that are not positive definite (their inverse is garbage).

    Positive definiteness is Sylvester's criterion on the leading minors, which the
    adjugate computes anyway, each against the block's largest diagonal element to its
    power (a minor at rounding level counts as zero). The minors are formed unscaled:
    with elements between 1e-100 and :data:`geodesy.covariance.MAX_VARIANCE` (1e24) a
    determinant stays within float64.
    """
    a, b, c = rows[0], rows[1], rows[2]
    scale = diagonal_scale(rows)
    out = np.empty_like(rows)
    # cofactors of [[a, b, c], [b, d, e], [c, e, f]]
    for k, (p, q, r, s) in enumerate(_COFACTORS):
        np.multiply(rows[p], rows[q], out=out[k])
        out[k] -= rows[r] * rows[s]
    det = a * out[0]
    det += b * out[1]
    det += c * out[2]
    with np.errstate(invalid="ignore", over="ignore"):
        bad = ~(
            (a > _TINY * scale)
            & (out[5] > _TINY * scale**2)
            & (det > _TINY * scale**3)
            & np.isfinite(det)
        )
    with np.errstate(divide="ignore", invalid="ignore"):
        out /= det
    return out, bad


_COFACTORS = ((3, 5, 4, 4), (2, 4, 1, 5), (1, 4, 2, 3), (0, 5, 2, 2), (1, 2, 0, 4), (0, 3, 1, 1))
"""Cofactor ``k`` of a packed block is ``rows[p] rows[q] - rows[r] rows[s]``: d f - e e,
c e - b f, b e - c d, a f - c c, b c - a e, a d - b b."""


def leading_minors_ok(rows: FloatArray, tol: float) -> BoolArray:
    """Whether every principal minor of each packed block (6, ...), divided by the
    block's largest diagonal element, is at least ``-tol`` (positive semi-definite)."""
    scale = diagonal_scale(rows)
    a, b, c, d, e, f = rows / np.where(scale > 0, scale, 1.0)
    ok = (a >= -tol) & (d >= -tol) & (f >= -tol)
    df_ee = d * f - e * e
    for minor in (a * d - b * b, a * f - c * c, df_ee):
        ok &= minor >= -tol
    ok &= a * df_ee - b * (b * f - c * e) + c * (b * e - c * d) >= -tol
    return ok
