"""Optimal two-view triangulation, general and planar (seed 000 secs. 3-4; its ref. 12).

Image points are pixels relative to the principal point; a correspondence is
``p = (x, y, x', y')``. Both procedures move ``p`` by the least amount
(reprojection error ``|p - p_hat|^2``) onto the constraint manifold, iterating the
first-order correction with the current correction ``p_tilde`` carried along (the
first iteration is the classical first approximation):

* general: the epipolar equation ``(xi(p), f) = 0``, ``f`` = vec(F) (one constraint);
* planar: ``x' x (H x) = 0``, three algebraically dependent constraints
  ``(xi^(k)(p), h) = 0`` handled with the rank-2 generalised inverse (eq. 15).

The vectors ``xi`` and their Jacobians ``T = d xi / d p`` are derived from the
constraints (the OCR'd eqs. 6, 12 and 26 carry typos); tests check them by finite
differences. Everything is vectorised over the points.

Seed 000: N. Yano, K. Kanatani, "Optimal planar scene triangulation", IPSJ SIG
Technical Report (CVIM).
"""

from __future__ import annotations

from collections.abc import Callable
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
from geodesy.photogrammetry.cameras import F0, Camera, fundamental_matrix

MAX_ITER = 100
MAX_SIGMA_PX = 1e6
"""Largest image noise (pixels) a covariance is predicted for: far beyond any image, and
its square far from overflow."""
TOL_PX2 = 1e-12  # relative change of the squared correction that ends the iteration
# (its rounding noise is ~1e-14 relative: products of f0^2-sized terms)


@dataclass(frozen=True)
class Triangulation:
    """Corrected correspondences and their 3-D points.

    Attributes
    ----------
    corrected_px : (n, 4) ndarray
        ``(x, y, x', y')`` on the constraint manifold (pixels).
    points : (n, 3) ndarray
        Reconstructed 3-D points (world units).
    reprojection_sq_px2 : (n,) ndarray
        ``|p - p_hat|^2`` per point (px^2).
    iterations : int
    covariance : (n, 3, 3) ndarray or None
        First-order covariance of ``points`` for independent image noise of
        ``sigma_px`` per coordinate (world units^2), when requested.
    """

    corrected_px: FloatArray
    points: FloatArray
    reprojection_sq_px2: FloatArray
    iterations: int
    covariance: FloatArray | None = None

    @property
    def points_covariance(self) -> FloatArray:
        """``covariance``, which must have been requested (an
        :class:`~geodesy.exceptions.OptionError` otherwise)."""
        if self.covariance is None:
            raise OptionError(
                "the triangulation was computed without covariance (sigma_px=None).",
                option="sigma_px",
            )
        return self.covariance

    @property
    def rms_reprojection_px(self) -> float:
        """``e`` of eq. (30): RMS correction per point over the 4 coordinates (px)."""
        return float(np.sqrt(np.mean(self.reprojection_sq_px2)))


# --- constraint vectors -------------------------------------------------------------------


def epipolar_xi(p: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``xi`` (n, 9) with ``(xi, vec F) = f0^2 (x1, F x2)`` and ``T = d xi/dp`` (n, 9, 4)."""
    x, y, xp, yp = p.T
    n = p.shape[0]
    f = np.full(n, F0)
    z = np.zeros(n)
    xi = np.stack([x * xp, x * yp, f * x, y * xp, y * yp, f * y, f * xp, f * yp, f * f], axis=1)
    T = np.stack(
        [
            np.stack([xp, z, x, z], 1),
            np.stack([yp, z, z, x], 1),
            np.stack([f, z, z, z], 1),
            np.stack([z, xp, y, z], 1),
            np.stack([z, yp, z, y], 1),
            np.stack([z, f, z, z], 1),
            np.stack([z, z, f, z], 1),
            np.stack([z, z, z, f], 1),
            np.stack([z, z, z, z], 1),
        ],
        axis=1,
    )
    return xi, T


def homography_xi(p: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``xi^(k)`` (n, 3, 9) of ``x' x (H x) = 0`` (vec H row-major), ``T^(k)`` (n, 3, 9, 4)."""
    x, y, xp, yp = p.T
    n = p.shape[0]
    f = np.full(n, F0)
    z = np.zeros(n)
    xi = np.stack(
        [
            np.stack([z, z, z, -f * x, -f * y, -f * f, x * yp, y * yp, f * yp], 1),
            np.stack([f * x, f * y, f * f, z, z, z, -x * xp, -y * xp, -f * xp], 1),
            np.stack([-x * yp, -y * yp, -f * yp, x * xp, y * xp, f * xp, z, z, z], 1),
        ],
        axis=1,
    )
    zr = np.stack([z, z, z, z], 1)
    T = np.stack(
        [
            np.stack(
                [
                    zr,
                    zr,
                    zr,
                    np.stack([-f, z, z, z], 1),
                    np.stack([z, -f, z, z], 1),
                    zr,
                    np.stack([yp, z, z, x], 1),
                    np.stack([z, yp, z, y], 1),
                    np.stack([z, z, z, f], 1),
                ],
                1,
            ),
            np.stack(
                [
                    np.stack([f, z, z, z], 1),
                    np.stack([z, f, z, z], 1),
                    zr,
                    zr,
                    zr,
                    zr,
                    np.stack([-xp, z, -x, z], 1),
                    np.stack([z, -xp, -y, z], 1),
                    np.stack([z, z, -f, z], 1),
                ],
                1,
            ),
            np.stack(
                [
                    np.stack([-yp, z, z, -x], 1),
                    np.stack([z, -yp, z, -y], 1),
                    np.stack([z, z, z, -f], 1),
                    np.stack([xp, z, x, z], 1),
                    np.stack([z, xp, y, z], 1),
                    np.stack([z, z, f, z], 1),
                    zr,
                    zr,
                    zr,
                ],
                1,
            ),
        ],
        axis=1,
    )
    return xi, T


def _pinv_rank(M: FloatArray, rank: int) -> FloatArray:
    """Generalised inverse of rank ``rank`` of symmetric (n, k, k) matrices (eq. 15)."""
    ev, vec = np.linalg.eigh(M)
    keep = ev[:, -rank:]
    V = vec[:, :, -rank:]
    return np.einsum("nir,nr,njr->nij", V, 1.0 / keep, V)


# --- corrections --------------------------------------------------------------------------


def _correct(
    p: FloatArray, step: Callable[[FloatArray, FloatArray], FloatArray], max_iter: int
) -> tuple[FloatArray, int]:
    p_hat = p.copy()
    p_tilde = np.zeros_like(p)
    e0 = np.inf
    for k in range(1, max_iter + 1):
        check_budget()
        p_tilde = step(p_hat, p_tilde)
        p_hat = p - p_tilde
        e = float(np.sum(p_tilde * p_tilde))
        if abs(e - e0) <= TOL_PX2 * max(1.0, e):
            return p_hat, k
        e0 = e
    raise ConvergenceError(
        f"triangulation did not converge in {max_iter} iterations.",
        iterations=max_iter,
        last_step_norm=abs(e - e0),
    )


def _epipolar_gradient(f_vec: FloatArray) -> Callable[[FloatArray], FloatArray]:
    """Gradient (n, 1, 4) of the epipolar constraint ``(xi(p), f)`` in the image coordinates."""
    return lambda p: np.einsum("nij,i->nj", epipolar_xi(p)[1], f_vec)[:, None, :]


def _homography_gradient(h_vec: FloatArray) -> Callable[[FloatArray], FloatArray]:
    """Gradients (n, 3, 4) of the three (rank-2) homography constraints ``(xi^(k)(p), h)``."""
    return lambda p: np.einsum("nkij,i->nkj", homography_xi(p)[1], h_vec)


def _general_step(f_vec: FloatArray) -> Callable[[FloatArray, FloatArray], FloatArray]:
    def step(p_hat: FloatArray, p_tilde: FloatArray) -> FloatArray:
        xi, T = epipolar_xi(p_hat)
        xi_star = xi + np.einsum("nij,nj->ni", T, p_tilde)
        Tf = np.einsum("nij,i->nj", T, f_vec)  # T^T f (n, 4)
        return (xi_star @ f_vec / np.sum(Tf * Tf, axis=1))[:, None] * Tf

    return step


def _planar_step(h_vec: FloatArray) -> Callable[[FloatArray, FloatArray], FloatArray]:
    def step(p_hat: FloatArray, p_tilde: FloatArray) -> FloatArray:
        xi, T = homography_xi(p_hat)
        xi_star = xi + np.einsum("nkij,nj->nki", T, p_tilde)
        Th = np.einsum("nkij,i->nkj", T, h_vec)  # T^(k)T h (n, 3, 4)
        W = _pinv_rank(np.einsum("nki,nli->nkl", Th, Th), 2)  # eq. (15)
        e = xi_star @ h_vec  # (xi^(l)*, h) (n, 3)
        return np.einsum("nkl,nl,nki->ni", W, e, Th)  # eq. (16)

    return step


def reconstruct(cam1: Camera, cam2: Camera, p: FloatArray) -> FloatArray:
    """3-D points (n, 3) from corrected correspondences (n, 4) by eqs. (9)-(10), least squares."""
    rows = []
    for cam, (u, v) in ((cam1, (p[:, 0], p[:, 1])), (cam2, (p[:, 2], p[:, 3]))):
        P = cam.projection_matrix
        rows.append((u / F0)[:, None] * P[2] - P[0])
        rows.append((v / F0)[:, None] * P[2] - P[1])
    A = np.stack(rows, axis=1)  # (n, 4, 4): A [X; 1] = 0
    M, b = A[:, :, :3], -A[:, :, 3]
    normal = np.swapaxes(M, 1, 2) @ M
    try:
        X = np.linalg.solve(normal, np.einsum("nki,nk->ni", M, b)[..., None])[..., 0]
    except np.linalg.LinAlgError:
        worst = int(np.argmax(np.linalg.cond(normal)))
        raise DegenerateGeometryError(
            f"triangulation: the two rays of point {worst} are parallel (a point at infinity, "
            "or a plane seen edge-on): it cannot be reconstructed."
        ) from None
    behind = (cam1.depth(X) <= 0) | (cam2.depth(X) <= 0)
    if behind.any():
        raise DegenerateGeometryError(
            f"triangulation: point {int(np.argmax(behind))} lies behind a camera."
        )
    return X


def _check(p1: ArrayLike, p2: ArrayLike) -> FloatArray:
    a, b = np.asarray(p1, dtype=float), np.asarray(p2, dtype=float)
    if a.ndim != 2 or a.shape[1] != 2 or a.shape != b.shape:
        raise InputShapeError(
            f"triangulation: expected two (n, 2) arrays of pixels, got {a.shape} and {b.shape}."
        )
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        raise InputShapeError("triangulation: image points hold NaN or inf.")
    return np.hstack([a, b])


def _result(
    p: FloatArray,
    corrected: FloatArray,
    iterations: int,
    cam1: Camera,
    cam2: Camera,
    gradient: Callable[[FloatArray], FloatArray],
    rank: int,
    sigma_px: float | None,
) -> Triangulation:
    if sigma_px is not None and not (0 < sigma_px <= MAX_SIGMA_PX):
        raise OptionError(
            f"triangulation: sigma_px must be in (0, {MAX_SIGMA_PX:g}] pixels, got {sigma_px}."
        )
    points = reconstruct(cam1, cam2, corrected)
    cov = None
    if sigma_px is not None:
        # First order: the correction moves p onto the constraint manifold along its normal
        # space, so d p_hat / d p is the orthogonal projector P onto the tangent space
        # (Kanatani's V0[p_hat]); the reconstruction is then differentiated numerically
        # (cheap: no iteration; h = 1e-3 px is far below the noise).
        G = gradient(corrected)  # (n, r, 4), rank ``rank``
        N = _pinv_rank(G @ np.swapaxes(G, 1, 2), rank)
        P = np.eye(4) - np.swapaxes(G, 1, 2) @ N @ G
        h = 1e-3

        def moved(e: FloatArray) -> FloatArray:
            return reconstruct(cam1, cam2, corrected + h * e)

        J = np.stack([(moved(e) - moved(-e)) / (2 * h) for e in np.eye(4)], axis=-1)  # (n, 3, 4)
        cov = sigma_px**2 * J @ P @ np.swapaxes(J, 1, 2)
        cov = 0.5 * (cov + np.swapaxes(cov, 1, 2))
    sq = np.sum((p - corrected) ** 2, axis=1)
    return Triangulation(corrected, points, sq, iterations, cov)


def triangulate(
    p1: ArrayLike,
    p2: ArrayLike,
    cam1: Camera,
    cam2: Camera,
    *,
    sigma_px: float | None = None,
    max_iter: int = MAX_ITER,
) -> Triangulation:
    """Optimal general two-view triangulation (iterative optimal correction; Hartley-Sturm optimum).

    Parameters
    ----------
    p1, p2 : (n, 2) array_like
        Corresponding image points in cameras 1 and 2 (pixels).
    cam1, cam2 : Camera
    sigma_px : float, optional
        Image noise per coordinate (pixels) for the predicted 3-D covariance.
    """
    p = _check(p1, p2)
    F = fundamental_matrix(cam1, cam2)
    f_vec = F.ravel() / np.linalg.norm(F)
    corrected, k = _correct(p, _general_step(f_vec), max_iter)
    return _result(p, corrected, k, cam1, cam2, _epipolar_gradient(f_vec), 1, sigma_px)


def triangulate_planar(
    p1: ArrayLike,
    p2: ArrayLike,
    cam1: Camera,
    cam2: Camera,
    H: ArrayLike,
    *,
    sigma_px: float | None = None,
    max_iter: int = MAX_ITER,
    first_approximation: bool = False,
) -> Triangulation:
    """Optimal planar triangulation with a known homography ``H`` (seed 000 sec. 4).

    ``H`` maps f0-normalised points of image 1 to image 2 (:func:`homography_from_plane`).
    ``first_approximation=True`` stops after the first iteration (the classical
    first-order correction).
    """
    p = _check(p1, p2)
    Hm = np.asarray(H, dtype=float)
    h_vec = Hm.ravel() / np.linalg.norm(Hm)
    if first_approximation:
        corrected, k = p - _planar_step(h_vec)(p, np.zeros_like(p)), 1
    else:
        corrected, k = _correct(p, _planar_step(h_vec), max_iter)
    return _result(p, corrected, k, cam1, cam2, _homography_gradient(h_vec), 2, sigma_px)
