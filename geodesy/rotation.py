"""Scale-rotation matrices from unnormalised quaternions (seed 001, eqs. 3, 10, 11).

Convention, used throughout the package: a quaternion is ``q = (q0, q1, q2, q3)``,
scalar first, *not* normalised; ``|q|^2`` is the scale factor ``s`` and
``S = s R`` acts on column vectors in the **position-vector** convention
(EPSG method 9606 / 1033): ``r' = S r + t`` rotates the point, not the axes.
Rotation vectors are ``angle * axis`` (radians unless a name says otherwise);
a positive angle turns counter-clockwise about the axis (right-handed).

Near the identity ``S - I`` is a tiny matrix that must not be formed as
``S - 1``: :func:`scale_rotation_minus_identity` evaluates it directly from the
quaternion *increment* ``dq = q - (1, 0, 0, 0)``.

Seed 001: T. Honda, H. Niitsuma, K. Kanatani, "Optimal computation of 3-D similarity:
Gauss-Newton vs. Gauss-Helmert", IPSJ SIG Technical Report (CVIM), 2011.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from geodesy._typing import FloatArray

IDENTITY_QUATERNION = np.array([1.0, 0.0, 0.0, 0.0])
RAD2MAS = 180.0 / np.pi * 3600.0e3
"""Radians to milliarcseconds."""


# [e_k]x for the unit vectors: [v]x = v @ _CROSS, each entry +-1 times one component (exact)
_CROSS = np.stack([np.cross(e, np.eye(3)).T.reshape(9) for e in np.eye(3)])


def _cross_matrix(v: FloatArray) -> FloatArray:
    """``[v]x`` such that ``[v]x @ y == np.cross(v, y)``; ``v`` is (..., 3)."""
    v = np.asarray(v, dtype=float)
    return (v @ _CROSS).reshape(*v.shape[:-1], 3, 3)


def _scale_rotation_formula(q: FloatArray) -> FloatArray:
    """Eq. (3) term by term at one quaternion (4,): what :data:`_S_OF_qq` is built from."""
    q0, v = q[0], q[1:]
    return (q0**2 - v @ v) * np.eye(3) + 2.0 * np.outer(v, v) + 2.0 * q0 * _cross_matrix(v)


def _polarised(i: int, j: int) -> FloatArray:
    """The symmetric bilinear form of eq. (3) at unit vectors ``e_i, e_j`` (3, 3)."""
    e = np.eye(4)
    if i == j:
        return _scale_rotation_formula(e[i])
    both = _scale_rotation_formula(e[i] + e[j])
    return 0.5 * (both - _scale_rotation_formula(e[i]) - _scale_rotation_formula(e[j]))


# S is quadratic in q: S = sum_ij q_i q_j K_ij with constant K_ij of 0 and +-1 (exact), so
# S and S - I are two small products for any stack of quaternions (no per-term arithmetic).
_S_OF_qq = np.stack([np.stack([_polarised(i, j).reshape(9) for j in range(4)]) for i in range(4)])
_S_OF_q = _S_OF_qq.transpose(1, 0, 2).reshape(4, 36)
"""(4, 36): ``q @ _S_OF_q`` is ``(sum_j q_j K_ij)_i`` laid out (4, 9)."""


def _bilinear(p: FloatArray, q: FloatArray) -> FloatArray:
    """``sum_ij p_i q_j K_ij`` (..., 3, 3) for quaternions ``p``, ``q`` (..., 4)."""
    inner = (q @ _S_OF_q).reshape(*q.shape[:-1], 4, 9)
    return (p[..., None, :] @ inner).reshape(*q.shape[:-1], 3, 3)


def scale_rotation_matrix(q: ArrayLike) -> FloatArray:
    """Scale-rotation matrix ``S = |q|^2 R`` of an unnormalised quaternion (eq. 3).

    Parameters
    ----------
    q : (..., 4) array_like
        Quaternion ``(q0, q1, q2, q3)``, scalar first; ``|q|^2`` is the scale.

    Returns
    -------
    S : (..., 3, 3) ndarray

    Examples
    --------
    >>> scale_rotation_matrix([2.0, 0.0, 0.0, 0.0])  # scale 4, no rotation
    array([[4., 0., 0.],
           [0., 4., 0.],
           [0., 0., 4.]])
    """
    q = np.asarray(q, dtype=float)
    return _bilinear(q, q)


def scale_rotation_minus_identity(dq: ArrayLike) -> FloatArray:
    """``S - I`` for ``q = (1, 0, 0, 0) + dq``, free of cancellation.

    ``S`` is the quadratic form ``S(q) = B(q, q)`` of eq. (3), so
    ``S - I = B(e0 + dq, e0 + dq) - B(e0, e0) = B(2 e0 + dq, dq)``: every term is a
    product with the increment and keeps full relative precision (with ``dq = (a, v)``,
    the diagonal holds ``(2 + a) a - |v|^2 + 2 v_i^2``, never ``1 + ... - 1``).

    Parameters
    ----------
    dq : (..., 4) array_like
        Quaternion increment from the identity.

    Returns
    -------
    (..., 3, 3) ndarray

    Examples
    --------
    >>> dq = [1e-9, 0.0, 0.0, 2e-9]
    >>> bool(np.allclose(scale_rotation_minus_identity(dq),
    ...                  scale_rotation_matrix(np.add([1, 0, 0, 0], dq)) - np.eye(3),
    ...                  rtol=0, atol=1e-15))
    True
    """
    dq = np.asarray(dq, dtype=float)
    return _bilinear(dq + _TWICE_IDENTITY, dq)


_TWICE_IDENTITY = 2.0 * IDENTITY_QUATERNION


def _derivative_matrices_at(q0: float, q1: float, q2: float, q3: float) -> FloatArray:
    """Eq. (11) written out: ``Q_0 .. Q_3`` at one quaternion (4, 3, 3)."""
    return np.array(
        [
            [[q0, -q3, q2], [q3, q0, -q1], [-q2, q1, q0]],
            [[q1, q2, q3], [q2, -q1, -q0], [q3, q0, -q1]],
            [[-q2, q1, q0], [q1, q2, q3], [-q0, q3, -q2]],
            [[-q3, -q0, q1], [q0, -q3, q2], [q1, q2, q3]],
        ]
    )


# Each entry of the Q_i is +-1 times one component of q: Q = q @ _Q_OF_q is exact.
_Q_OF_q = np.stack([_derivative_matrices_at(*e).reshape(36) for e in np.eye(4)])


def quaternion_derivative_matrices(q: ArrayLike) -> FloatArray:
    """The matrices ``Q_i`` with ``dS/dq_i = 2 Q_i`` (eqs. 10-11).

    ``S`` is quadratic in ``q``, so each ``Q_i`` is linear in ``q``: one product with a
    constant (4, 36) matrix of +-1 and 0 for any stack of quaternions.

    Parameters
    ----------
    q : (..., 4) array_like

    Returns
    -------
    Q : (..., 4, 3, 3) ndarray
        ``Q[..., i, :, :]`` is ``Q_i`` of eq. (11).
    """
    q = np.asarray(q, dtype=float)
    return (q @ _Q_OF_q).reshape(*q.shape[:-1], 4, 3, 3)


def quaternion_jacobian(Q: FloatArray, x: FloatArray) -> FloatArray:
    """``U = d(S x)/dq = 2 (Q_0 x, Q_1 x, Q_2 x, Q_3 x)`` per point (eqs. 16, 31).

    Parameters
    ----------
    Q : (..., 4, 3, 3) ndarray
        From :func:`quaternion_derivative_matrices`.
    x : (..., n, 3) ndarray
        Points.

    Returns
    -------
    U : (..., n, 3, 4) ndarray
    """
    # one matrix product for all points and all four Q_i, laid out as (n, 3, 4) already
    return (x @ quaternion_jacobian_matrix(Q)).reshape(*x.shape[:-1], 3, 4)


def quaternion_jacobian_matrix(Q: FloatArray) -> FloatArray:
    """``M`` (..., 3, 12) with ``M[k, 4 r + i] = 2 Q_i[r, k]``: ``U(x) = (x @ M)`` laid out
    as (3, 4), linear in the point ``x`` (the factor 2 is exact)."""
    return 2.0 * Q.swapaxes(-3, -1).reshape(*Q.shape[:-3], 3, 12)


def quaternion_increment(scale_change: ArrayLike, rotvec: ArrayLike) -> FloatArray:
    """Increment ``dq = q - (1, 0, 0, 0)`` of ``q = sqrt(s) (cos(w/2), sin(w/2) n)``.

    Evaluated without forming ``sqrt(s) cos(w/2) - 1`` (:func:`scaled_quaternion_increment`)
    so that small rotations and scale changes keep their relative precision. ``q0 >= 0``
    (angle <= 180 deg).

    Parameters
    ----------
    scale_change : float or (...,) array_like
        ``s - 1`` (dimensionless).
    rotvec : (..., 3) array_like
        Rotation vector ``w n`` (radians), position-vector convention.

    Returns
    -------
    dq : (..., 4) ndarray

    Examples
    --------
    >>> dq = quaternion_increment(0.0, [0.0, 0.0, np.pi / 2])
    >>> bool(np.allclose(scale_rotation_matrix(dq + [1, 0, 0, 0]),
    ...                  [[0, -1, 0], [1, 0, 0], [0, 0, 1]]))
    True
    """
    w = np.asarray(rotvec, dtype=float)
    half = 0.5 * np.sqrt(np.sum(w * w, axis=-1))
    # the unit quaternion (cos(w/2), sin(w/2) n), sin(w/2) / w = sinc(w / (2 pi)) / 2
    q = np.concatenate([np.cos(half)[..., None], (0.5 * np.sinc(half / np.pi))[..., None] * w], -1)
    return scaled_quaternion_increment(scale_change, q)


def _horn_matrix() -> FloatArray:
    """(9, 16): Horn's symmetric matrix ``K(H)`` (row-major 4x4) of a 3x3 matrix ``H``
    (row-major 9), with ``q^T K(H) q = tr(R(q)^T H)`` for every unit quaternion ``q``.

    ``K`` is linear in ``H``: the diagonal is ``tr H``, ``H00 - H11 - H22``, ... and the
    off-diagonal elements are ``H21 - H12``, ``H01 + H10``, ... For a rotation matrix,
    ``K(R) = 4 q q^T - I``."""
    coef = np.zeros((3, 3, 4, 4))
    for k in range(3):  # the diagonal: +H_kk in row 0 and k + 1, -H_kk in the others
        for i in range(4):
            coef[k, k, i, i] = 1.0 if i in (0, k + 1) else -1.0
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):  # (i, j, k) cyclic
        coef[k, j, 0, i + 1] = coef[k, j, i + 1, 0] = 1.0  # H_kj - H_jk
        coef[j, k, 0, i + 1] = coef[j, k, i + 1, 0] = -1.0
        coef[j, k, j + 1, k + 1] = coef[j, k, k + 1, j + 1] = 1.0  # H_jk + H_kj
        coef[k, j, j + 1, k + 1] = coef[k, j, k + 1, j + 1] = 1.0
    return coef.reshape(9, 16)


_HORN = _horn_matrix()


def optimal_rotation_quaternion(H: ArrayLike) -> FloatArray:
    """Unit quaternion (``q0 >= 0``) of the rotation ``R`` that maximises ``tr(R^T H)``.

    The eigenvector of the largest eigenvalue of Horn's 4x4 matrix ``K(H)``: with
    ``H = sum_a y_a x_a^T`` it is the least-squares rotation of the points ``x`` onto
    ``y``, always a rotation (never a reflection), the same as the SVD solution with
    its determinant correction (Kabsch/Umeyama). One symmetric 4x4 eigen-decomposition
    per matrix, and the quaternion without a round trip through ``R``.

    Parameters
    ----------
    H : (..., 3, 3) array_like
        Cross-covariance matrices ``sum y x^T``.

    Returns
    -------
    q : (..., 4) ndarray
        Scalar first, position-vector convention.

    References
    ----------
    .. [1] B. K. P. Horn, "Closed-form solution of absolute orientation using unit
       quaternions", J. Opt. Soc. Am. A 4 (1987) 629-642.

    Examples
    --------
    >>> R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # 90 deg about z
    >>> q = optimal_rotation_quaternion(R)  # H = R for points on the axes
    >>> bool(np.allclose(scale_rotation_matrix(q), R))
    True
    """
    H = np.asarray(H, dtype=float)
    lead = H.shape[:-2]
    K = (H.reshape(*lead, 9) @ _HORN).reshape(*lead, 4, 4)
    q = np.linalg.eigh(K)[1][..., :, -1]  # eigenvalues ascending
    return q * np.where(q[..., :1] < 0.0, -1.0, 1.0)


def scaled_quaternion_increment(scale_change: ArrayLike, q: ArrayLike) -> FloatArray:
    """Increment ``dq = sqrt(s) q - (1, 0, 0, 0)`` of a unit quaternion ``q`` (..., 4),
    ``q0 >= 0``, scaled to the scale factor ``s = 1 + scale_change``.

    ``q0 - 1 = -|v|^2 / (1 + q0)``: small rotations keep their relative precision.

    Examples
    --------
    >>> scaled_quaternion_increment(1e-9, [1.0, 0.0, 0.0, 0.0])
    array([5.e-10, 0.e+00, 0.e+00, 0.e+00])
    """
    q = np.asarray(q, dtype=float)
    v = q[..., 1:]
    ds = np.asarray(scale_change, dtype=float)
    sqrt_s = np.sqrt(1.0 + ds)
    # sqrt(s) q0 - 1 = (sqrt(s) - 1) q0 + (q0 - 1)
    d0 = ds / (sqrt_s + 1.0) * q[..., 0] - np.sum(v * v, axis=-1) / (1.0 + q[..., 0])
    return np.concatenate([d0[..., None], sqrt_s[..., None] * v], axis=-1)


def _canonical(q: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(sign, q0, v)`` with ``sign * q`` in the half-space ``q0 >= 0`` (q and -q are the
    same rotation)."""
    q = np.asarray(q, dtype=float)
    sign = np.where(q[..., 0] >= 0, 1.0, -1.0)
    return sign, sign * q[..., 0], sign[..., None] * q[..., 1:]


def rotvec_from_quaternion(q: ArrayLike) -> FloatArray:
    """Rotation vector (radians) of the rotation part of ``q`` (..., 4); angle in [0, pi].

    Examples
    --------
    >>> rotvec_from_quaternion([2.0, 0.0, 0.0, 0.0])
    array([0., 0., 0.])
    """
    _, q0, v = _canonical(q)
    a = np.sqrt(np.sum(v * v, axis=-1))
    return (2.0 * _atan_ratio(a, q0))[..., None] * v


def _atan_ratio(a: FloatArray, q0: FloatArray) -> FloatArray:
    """``atan2(a, q0) / a`` (``a, q0 >= 0``) with its limit ``1 / q0`` as ``a -> 0``."""
    small = a < 1e-6 * q0  # then q0 > 0; each branch divides only where it is used
    q0_small = np.where(small, q0, 1.0)
    series = (1.0 - (a / q0_small) ** 2 / 3.0) / q0_small  # next term r^4/5 is below eps
    exact = np.arctan2(a, q0) / np.where(small, 1.0, a)
    return np.where(small, series, exact)


def rotvec_jacobian(q: ArrayLike) -> FloatArray:
    """Jacobian ``d rotvec / d q`` (radians per unit of q) of :func:`rotvec_from_quaternion`.

    With ``phi = atan2(|v|, q0)`` and ``w = 2 phi v / |v|``:
    ``dw/dq0 = -2 v / |q|^2`` and
    ``dw/dv = 2 [q0 v v^T / (|v|^2 |q|^2) + (phi / |v|) (I - v v^T / |v|^2)]``.

    Parameters
    ----------
    q : (..., 4) array_like

    Returns
    -------
    (..., 3, 4) ndarray
    """
    sign, q0, v = _canonical(q)
    a2 = np.sum(v * v, axis=-1)
    q2 = q0 * q0 + a2
    ratio = _atan_ratio(np.sqrt(a2), q0)  # phi / |v|
    # Regrouped as 2 [ratio I + coeff v v^T] with coeff = (q0/|q|^2 - ratio) / |v|^2,
    # whose limit as |v| -> 0 is -2 / (3 q0^3) (series of both terms).
    small = a2 < 1e-12 * q0 * q0  # then q0 > 0
    coeff = np.where(
        small,
        -2.0 / (3.0 * np.where(small, q0, 1.0) ** 3),
        (q0 / q2 - ratio) / np.where(small, 1.0, a2),
    )
    dv = 2.0 * (
        ratio[..., None, None] * np.eye(3)
        + coeff[..., None, None] * v[..., :, None] * v[..., None, :]
    )
    d0 = -2.0 * v / q2[..., None]
    return sign[..., None, None] * np.concatenate([d0[..., None], dv], axis=-1)
