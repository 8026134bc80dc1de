"""Calibrated cameras and projection matrices (seed 000 eqs. 9-10).

Convention: the *standard camera* has its centre at the origin, optical axis along
+Z and focal length ``F0``. A camera is the standard camera rotated by ``R`` and
moved to ``t`` (its centre), with focal length ``f``: a world point ``X`` has
camera coordinates ``R^T (X - t)``. Image points ``(x, y)`` are pixels relative to
the principal point, and ``(x/F0, y/F0, 1) ~ diag(1, 1, F0/f) R^T (X - t)``, so
``P = diag(1, 1, F0/f) [R^T, -R^T t]`` (the OCR'd eq. 10 prints ``-R t``; the
derivation gives ``-R^T t``).

Seed 000: N. Yano, K. Kanatani, "Optimal planar scene triangulation", IPSJ SIG
Technical Report (CVIM).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from geodesy._typing import FloatArray
from geodesy.exceptions import CameraError, DegenerateGeometryError

F0 = 600.0
"""Scaling constant of image coordinates (pixels), as in the seed."""


@dataclass(frozen=True)
class Camera:
    """A calibrated camera.

    Attributes
    ----------
    rotation : (3, 3) ndarray
        ``R``: orientation relative to the standard camera (columns: camera axes in
        world coordinates).
    centre : (3,) ndarray
        ``t``: position of the lens centre (world units, e.g. m).
    focal_px : float
        Focal length ``f`` (pixels).
    """

    rotation: FloatArray
    centre: FloatArray
    focal_px: float

    def __post_init__(self) -> None:
        R = np.asarray(self.rotation, dtype=float)
        valid = (
            R.shape == (3, 3) and bool(np.isfinite(R).all()) and bool(np.abs(R).max() <= 1 + 1e-9)
        )
        if not valid or not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
            raise CameraError("Camera: rotation must be a 3x3 rotation matrix.")
        if not (self.focal_px > 0 and np.isfinite(self.focal_px)):
            raise CameraError("Camera: focal_px must be positive.")
        object.__setattr__(self, "rotation", R)
        centre = np.asarray(self.centre, dtype=float).reshape(3)
        if not np.isfinite(centre).all():
            raise CameraError("Camera: centre must be finite.")
        object.__setattr__(self, "centre", centre)

    @property
    def projection_matrix(self) -> FloatArray:
        """``P`` (3, 4) of eq. (10) (f0-normalised homogeneous image coordinates)."""
        Rt = self.rotation.T
        return np.diag([1.0, 1.0, F0 / self.focal_px]) @ np.hstack(
            [Rt, -(Rt @ self.centre)[:, None]]
        )

    def depth(self, points: ArrayLike) -> FloatArray:
        """Depth along the optical axis (world units) of (n, 3) points; > 0 in front."""
        X = np.atleast_2d(np.asarray(points, dtype=float))
        return (X - self.centre) @ self.rotation[:, 2]

    def project(self, points: ArrayLike) -> FloatArray:
        """Image coordinates (n, 2), pixels, of (n, 3) world points."""
        X = np.atleast_2d(np.asarray(points, dtype=float))
        h = np.hstack([X, np.ones((X.shape[0], 1))]) @ self.projection_matrix.T
        return F0 * h[:, :2] / h[:, 2:3]


def look_at(
    centre: ArrayLike, target: ArrayLike, focal_px: float, up: ArrayLike = (0.0, -1.0, 0.0)
) -> Camera:
    """A camera at ``centre`` looking at ``target``; image x along ``up x axis``."""
    c, g = np.asarray(centre, dtype=float), np.asarray(target, dtype=float)
    z = (g - c) / np.linalg.norm(g - c)
    x = np.cross(np.asarray(up, dtype=float), z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return Camera(np.column_stack([x, y, z]), c, focal_px)


def fundamental_matrix(cam1: Camera, cam2: Camera) -> FloatArray:
    """``F`` with ``(x1, F x2) = 0`` for f0-normalised image points of one scene point.

    With ``x_i ~ K_i R_i^T (X - t_i)``, the rays ``K1^-1 x1`` and ``R K2^-1 x2`` (camera-1
    coordinates) and the baseline ``b`` are coplanar: ``F = K1^-T [b]x R K2^-1``.
    """
    if np.linalg.norm(cam2.centre - cam1.centre) == 0:
        raise DegenerateGeometryError("the two cameras share their centre: no baseline, no depth.")
    K1 = np.diag([1.0, 1.0, F0 / cam1.focal_px])
    K2 = np.diag([1.0, 1.0, F0 / cam2.focal_px])
    R = cam1.rotation.T @ cam2.rotation  # camera-2 axes in camera-1 coordinates
    b = cam1.rotation.T @ (cam2.centre - cam1.centre)  # baseline in camera-1 coordinates
    E = np.array([[0, -b[2], b[1]], [b[2], 0, -b[0]], [-b[1], b[0], 0]]) @ R  # X1 . (b x R X2) = 0
    return np.linalg.inv(K1).T @ E @ np.linalg.inv(K2)
