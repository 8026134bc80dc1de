"""One entry for the service and the CLI: correspondences + cameras [+ plane] -> 3-D points.

Seed 000: N. Yano, K. Kanatani, "Optimal planar scene triangulation", IPSJ SIG
Technical Report (CVIM).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from geodesy._typing import FloatArray
from geodesy.exceptions import OptionError
from geodesy.limits import MAX_COORDINATE
from geodesy.photogrammetry.cameras import Camera
from geodesy.photogrammetry.homography import estimate_homography, homography_from_plane
from geodesy.photogrammetry.triangulation import Triangulation, triangulate, triangulate_planar


@dataclass(frozen=True)
class SceneReconstruction:
    """Triangulated points, how they were obtained, and the homography used (planar cases)."""

    triangulation: Triangulation
    mode: str  # "general", "planar (known plane)", "planar (estimated homography)"
    homography: FloatArray | None


def triangulate_points(
    p1: ArrayLike,
    p2: ArrayLike,
    cam1: Camera,
    cam2: Camera,
    *,
    plane: tuple[ArrayLike, float] | None = None,
    estimate_plane: bool = False,
    sigma_px: float | None = 1.0,
    plane_sigma: float | None = None,
) -> SceneReconstruction:
    """Optimal triangulation: general, on a known plane ``(normal, distance)``, or on a plane
    whose homography is estimated from the correspondences (seed 000 sec. 6).

    ``sigma_px`` (pixels per coordinate) sets the predicted covariance of the points
    (world units^2); ``None`` skips it. Points triangulated on a plane have no error
    across it: their covariance has rank 2, and two epochs of such points cannot feed
    :func:`geodesy.estimate_similarity` (the moved plane's normal is the null
    direction of both epochs). ``plane_sigma`` (world units) is the uncertainty of
    the plane itself along its normal n; ``plane_sigma^2 n n^T`` is added to every
    planar point's covariance (n of the known plane, or of the least-squares plane
    through the points when the homography is estimated).

    See Also
    --------
    geodesy.photogrammetry.triangulate
        Two-view triangulation of one point set.
    geodesy.photogrammetry.triangulate_planar
        Points known to lie on a plane.
    """
    if plane is not None and estimate_plane:
        raise OptionError("triangulate_points: give a plane or ask to estimate it, not both.")
    if plane_sigma is not None and not (0 < plane_sigma <= MAX_COORDINATE):
        raise OptionError(
            f"triangulate_points: plane_sigma must be in (0, {MAX_COORDINATE:g}] world units, "
            f"got {plane_sigma}."
        )
    if plane is not None:
        normal, distance = plane
        H = homography_from_plane(np.asarray(normal, dtype=float), float(distance), cam1, cam2)
        tri = triangulate_planar(p1, p2, cam1, cam2, H, sigma_px=sigma_px)
        return SceneReconstruction(_widen(tri, normal, plane_sigma), "planar (known plane)", H)
    if estimate_plane:
        H = estimate_homography(p1, p2).matrix
        tri = triangulate_planar(p1, p2, cam1, cam2, H, sigma_px=sigma_px)
        # the least-squares plane through the points: the last right singular vector
        normal = np.linalg.svd(tri.points - tri.points.mean(axis=0))[2][-1]
        return SceneReconstruction(
            _widen(tri, normal, plane_sigma), "planar (estimated homography)", H
        )
    if plane_sigma is not None:
        raise OptionError("triangulate_points: plane_sigma needs a plane (known or estimated).")
    return SceneReconstruction(triangulate(p1, p2, cam1, cam2, sigma_px=sigma_px), "general", None)


def _widen(tri: Triangulation, normal: ArrayLike, plane_sigma: float | None) -> Triangulation:
    """Add ``plane_sigma^2 n n^T`` (the plane's own uncertainty) to each covariance."""
    if plane_sigma is None or tri.covariance is None:
        return tri
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    return replace(tri, covariance=tri.covariance + plane_sigma**2 * np.outer(n, n))
