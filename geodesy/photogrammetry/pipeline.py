"""One entry for the service and the CLI: correspondences + cameras [+ plane] -> 3-D points."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from geodesy._typing import FloatArray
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
) -> SceneReconstruction:
    """Optimal triangulation: general, on a known plane ``(normal, distance)``, or on a plane
    whose homography is estimated from the correspondences (seed 000 sec. 6).

    ``sigma_px`` (pixels per coordinate) sets the predicted covariance of the points
    (world units^2); ``None`` skips it. Points triangulated on a known plane have no
    error across it: their covariance has rank 2.
    """
    if plane is not None and estimate_plane:
        raise ValueError("triangulate_points: give a plane or ask to estimate it, not both.")
    if plane is not None:
        normal, distance = plane
        H = homography_from_plane(np.asarray(normal, dtype=float), float(distance), cam1, cam2)
        tri = triangulate_planar(p1, p2, cam1, cam2, H, sigma_px=sigma_px)
        return SceneReconstruction(tri, "planar (known plane)", H)
    if estimate_plane:
        H = estimate_homography(p1, p2).matrix
        tri = triangulate_planar(p1, p2, cam1, cam2, H, sigma_px=sigma_px)
        return SceneReconstruction(tri, "planar (estimated homography)", H)
    return SceneReconstruction(triangulate(p1, p2, cam1, cam2, sigma_px=sigma_px), "general", None)
