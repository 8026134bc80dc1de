"""Plane homography of two calibrated views and its decomposition (seed 000, secs. 2 and 5)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from geodesy._typing import FloatArray
from geodesy.photogrammetry.cameras import F0, Camera


def homography_from_plane(
    normal: ArrayLike, distance: float, cam1: Camera, cam2: Camera
) -> FloatArray:
    """``H`` (3, 3) with ``x2 ~ H x1`` (f0-normalised) for points on the plane ``(n, X) = d``.

    Derived as ``H = diag(1, 1, F0/f2) R2^T (I + (t1 - t2) n^T / (d - (n, t1))) R1
    diag(1, 1, f1/F0)``, equal to the product form of eq. (2).
    """
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    t1, t2 = cam1.centre, cam2.centre
    core = np.eye(3) + np.outer(t1 - t2, n) / (distance - n @ t1)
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
    best, score = None, -1
    for sol in solutions:
        depth1 = sol.distance / (m @ sol.normal)
        X = depth1[:, None] * m  # camera-1 coordinates
        depth2 = (X - sol.translation) @ sol.rotation[:, 2]
        ok = int(np.sum((depth1 > 0) & (depth2 > 0)))
        if ok > score:
            best, score = sol, ok
    return best
