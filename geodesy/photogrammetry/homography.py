"""Plane homography of two calibrated views and its decomposition (seed 000, secs. 2 and 5).

Seed 000: N. Yano, K. Kanatani, "Optimal planar scene triangulation", IPSJ SIG
Technical Report (CVIM).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from geodesy._typing import FloatArray
from geodesy.budget import check_budget
from geodesy.exceptions import (
    ConvergenceError,
    DegenerateGeometryError,
    InputShapeError,
    OptionError,
)
from geodesy.limits import MAX_COORDINATE
from geodesy.photogrammetry.cameras import F0, Camera
from geodesy.photogrammetry.triangulation import (
    _check,
    _correct,
    _pinv_rank,
    _planar_step,
    homography_xi,
)


def homography_from_plane(
    normal: ArrayLike, distance: float, cam1: Camera, cam2: Camera
) -> FloatArray:
    """``H`` (3, 3) with ``x2 ~ H x1`` (f0-normalised) for points on the plane ``(n, X) = d``.

    Derived as ``H = diag(1, 1, F0/f2) R2^T (I + (t1 - t2) n^T / (d - (n, t1))) R1
    diag(1, 1, f1/F0)``, equal to the product form of eq. (2).
    """
    n = np.asarray(normal, dtype=float)
    length = float(np.linalg.norm(n)) if n.shape == (3,) and np.isfinite(n).all() else 0.0
    if not length > 0:
        raise InputShapeError(
            f"homography_from_plane: the normal must be 3 finite numbers, "
            f"not all zero, got {normal!r}."
        )
    if not (np.isfinite(distance) and abs(distance) <= MAX_COORDINATE):
        raise InputShapeError(
            f"homography_from_plane: the distance must be finite and at most "
            f"{MAX_COORDINATE:g} in magnitude, got {distance!r}."
        )
    n = n / length
    t1, t2 = cam1.centre, cam2.centre
    offset = distance - n @ t1
    if offset == 0:
        raise DegenerateGeometryError(
            "homography_from_plane: the plane passes through the centre of camera 1."
        )
    core = np.eye(3) + np.outer(t1 - t2, n) / offset
    return (
        np.diag([1.0, 1.0, F0 / cam2.focal_px])
        @ cam2.rotation.T
        @ core
        @ cam1.rotation
        @ np.diag([1.0, 1.0, cam1.focal_px / F0])
    )


@dataclass(frozen=True)
class PlaneMotion:
    """One solution of the decomposition, in the frame of camera 1.

    ``normal``/``distance``: the plane ``(n, X) = d`` in camera-1 coordinates, with the
    baseline as unit of length (``|translation| = 1``); ``rotation``/``translation``:
    camera 2 relative to camera 1 (axes and centre in camera-1 coordinates).
    """

    normal: FloatArray
    distance: float
    rotation: FloatArray
    translation: FloatArray


def decompose_homography(H: ArrayLike, f1: float, f2: float) -> list[PlaneMotion]:
    """The solutions {n, d, R, t} of ``H`` (eqs. 18-22), two pairs differing by the sign of n, t.

    With camera 1 as the standard camera, ``H~ = diag(1,1,f2/F0) H diag(1,1,F0/f1)`` equals
    ``R^T (I - t n^T / d)`` up to scale. Returns the four candidates; use
    :func:`choose_by_depth` to keep the one that puts the points in front of both cameras.
    """
    Ht = np.diag([1.0, 1.0, f2 / F0]) @ np.asarray(H, dtype=float) @ np.diag([1.0, 1.0, F0 / f1])
    Ht = Ht / np.cbrt(np.linalg.det(Ht))  # eq. (19)
    _, s, Vt = np.linalg.svd(Ht)
    s1, s2, s3 = s
    v1, v3 = Vt[0], Vt[2]
    a, b = np.sqrt(max(s1**2 - s2**2, 0.0)), np.sqrt(max(s2**2 - s3**2, 0.0))
    out = []
    for sign in (1.0, -1.0):
        n = a * v1 + sign * b * v3
        n /= np.linalg.norm(n)
        d = s2 / (s1 - s3)  # eq. (21)
        t = -s3 * a * v1 + sign * s1 * b * v3
        t /= np.linalg.norm(t)  # eq. (22)
        R = (np.eye(3) + s2**3 * np.outer(n, t) / d) @ Ht.T / s2
        for flip in (1.0, -1.0):
            out.append(PlaneMotion(flip * n, d, R, flip * t))
    return out


def choose_by_depth(solutions: list[PlaneMotion], p1: ArrayLike, f1: float) -> PlaneMotion:
    """The solution whose plane lies in front of camera 1 for the points ``p1`` (pixels).

    A point of image 1 with ray ``m = (x, y, f1)`` meets the plane at depth
    ``d / (n, m)``: the positive-depth rule keeps the candidates with ``(n, m) > 0``
    for all points; of the two left, the one with camera 2 also seeing positive
    depths is returned.
    """
    q = np.asarray(p1, dtype=float)
    m = np.column_stack([q, np.full(len(q), f1)])
    best, score = solutions[0], -1
    for sol in solutions:
        depth1 = sol.distance / (m @ sol.normal)
        X = depth1[:, None] * m  # camera-1 coordinates
        depth2 = (X - sol.translation) @ sol.rotation[:, 2]
        ok = int(np.sum((depth1 > 0) & (depth2 > 0)))
        if ok > score:
            best, score = sol, ok
    return best


@dataclass(frozen=True)
class HomographyFit:
    """An estimated homography.

    Attributes
    ----------
    matrix : (3, 3) ndarray
        ``H`` (unit Frobenius norm, sign with ``H[2, 2] >= 0``).
    corrected_px : (n, 4) ndarray
        Correspondences corrected onto ``H`` (pixels): the optimal planar
        triangulation of the data with this ``H``.
    reprojection_sq_px2 : float
        ``sum |p - p_hat|^2`` (px^2).
    iterations : int
    method : str
    """

    matrix: FloatArray
    corrected_px: FloatArray
    reprojection_sq_px2: float
    iterations: int
    method: str

    @property
    def rms_reprojection_px(self) -> float:
        """``e`` of eq. (30) (px)."""
        return float(np.sqrt(self.reprojection_sq_px2 / len(self.corrected_px)))


def _unit(h: FloatArray) -> FloatArray:
    h = h / np.linalg.norm(h)
    return -h if h[8] < 0 else h


def _fns(xi: FloatArray, T: FloatArray, h: FloatArray, max_iter: int) -> tuple[FloatArray, int]:
    """Multi-constraint FNS (Sampson error).

    Minimises ``sum_a sum_kl W_a^kl (xi_a^k, h)(xi_a^l, h)`` with
    ``W_a = ((h, V^kl h))_2^-``: ``h`` is the eigenvector of ``M - L`` whose eigenvalue
    is nearest 0, ``M = sum W^kl xi^k xi^lT``, ``L = sum v^k v^l V^kl``, ``v = W (xi, h)``.
    """
    for k in range(1, max_iter + 1):
        check_budget()
        Tq = np.einsum("nkij,i->nkj", T, h)  # T^(k)T h
        W = _pinv_rank(np.einsum("nki,nli->nkl", Tq, Tq), 2)
        e = xi @ h  # (n, 3)
        v = np.einsum("nkl,nl->nk", W, e)
        M = np.einsum("nkl,nki,nlj->ij", W, xi, xi)
        # L = sum_a sum_kl v_k v_l V^(kl),  V^(kl) = T^(k) T^(l)T
        Tv = np.einsum("nk,nkij->nij", v, T)  # sum_k v_k T^(k)  (n, 9, 4)
        L = np.einsum("nij,nlj->il", Tv, Tv)
        ev, vec = np.linalg.eigh(M - L)
        new = _unit(vec[:, int(np.argmin(np.abs(ev)))])
        if min(np.linalg.norm(new - h), np.linalg.norm(new + h)) < 1e-12:
            return new, k
        h = new
    raise ConvergenceError(
        f"FNS did not converge in {max_iter} iterations.",
        iterations=max_iter,
        last_step_norm=float(np.linalg.norm(new - h)),
    )


DEGENERATE_RTOL = 1e-12
"""The second-smallest eigenvalue of ``sum xi xi^T`` below this times the largest: the
algebraic system has more than one solution (a two-dimensional null space)."""


def estimate_homography(
    p1: ArrayLike, p2: ArrayLike, *, method: str = "exact", max_iter: int = 100
) -> HomographyFit:
    """Homography from >= 4 correspondences (pixels) (seed 000 sec. 6).

    ``method``: ``"least_squares"`` (algebraic, smallest eigenvector of ``sum xi xi^T``;
    the initial value), ``"fns"`` (multi-constraint FNS on the Sampson error), or
    ``"exact"`` (default: reprojection error minimised by alternating the optimal
    planar triangulation with FNS on the corrected ``xi*``, eqs. 23-29).
    """
    if method not in ("least_squares", "fns", "exact"):
        raise OptionError(f"estimate_homography: unknown method {method!r}.")
    p = _check(p1, p2)
    if len(p) < 4:
        raise DegenerateGeometryError(f"estimate_homography: need 4 correspondences, got {len(p)}.")
    xi, T = homography_xi(p)
    ev, vec = np.linalg.eigh(np.einsum("nki,nkj->ij", xi, xi))
    if ev[1] <= DEGENERATE_RTOL * ev[-1]:  # more than one homography fits exactly
        raise DegenerateGeometryError(
            "estimate_homography: the correspondences do not determine a homography "
            "(fewer than 4 distinct points, or points too nearly on one line)."
        )
    h = _unit(vec[:, 0])
    iterations = 0
    if method == "fns":
        h, iterations = _fns(xi, T, h, max_iter)
    elif method == "exact":
        h, _ = _fns(xi, T, h, max_iter)
        p_hat, p_tilde, e0 = p.copy(), np.zeros_like(p), np.inf
        for iterations in range(1, max_iter + 1):  # noqa: B007 (returned)
            xi_hat, T_hat = homography_xi(p_hat)
            xi_star = xi_hat + np.einsum("nkij,nj->nki", T_hat, p_tilde)  # eq. (26)
            h, _ = _fns(xi_star, T_hat, h, max_iter)
            p_tilde = _planar_step(h)(p_hat, p_tilde)  # eq. (28)
            p_hat = p - p_tilde
            e = float(np.sum(p_tilde * p_tilde))  # eq. (29)
            if abs(e - e0) <= 1e-12 * max(e, 1.0):
                break
            e0 = e
        else:
            raise ConvergenceError(
                "estimate_homography did not converge.",
                iterations=max_iter,
                last_step_norm=abs(e - e0),
            )
    corrected = _correct_onto(p, h, max_iter)
    return HomographyFit(
        h.reshape(3, 3), corrected, float(np.sum((p - corrected) ** 2)), iterations, method
    )


def _correct_onto(p: FloatArray, h: FloatArray, max_iter: int) -> FloatArray:
    return _correct(p, _planar_step(h), max_iter)[0]
