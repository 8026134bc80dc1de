"""POST /v1/triangulations."""

from __future__ import annotations

import numpy as np

from app.schemas import CameraIn, TriangulatedPoint, TriangulationRequest, TriangulationResponse
from app.services.errors import (
    InvalidDataError,
)
from geodesy.budget import time_budget
from geodesy.photogrammetry import Camera, triangulate_points


def _camera(c: CameraIn) -> Camera:
    try:
        return Camera(np.array(c.rotation), np.array(c.centre), c.focal_px)
    except ValueError as err:
        raise InvalidDataError(str(err)) from None


def triangulations(req: TriangulationRequest, budget_s: float) -> TriangulationResponse:
    """Triangulate the request's points within ``budget_s`` (s) of wall-clock time."""
    p1 = np.array([p.p1 for p in req.points], dtype=float)
    p2 = np.array([p.p2 for p in req.points], dtype=float)
    plane = None if req.plane is None else (np.array(req.plane.normal), req.plane.distance)
    with time_budget(budget_s):
        out = triangulate_points(
            p1,
            p2,
            _camera(req.camera1),
            _camera(req.camera2),
            plane=plane,
            estimate_plane=req.estimate_plane,
            sigma_px=req.sigma_px,
            plane_sigma=req.plane_sigma,
        )
    t = out.triangulation
    xyz, cov, corr = t.points.tolist(), t.points_covariance.tolist(), t.corrected_px.tolist()
    return TriangulationResponse(
        mode=out.mode,
        rms_reprojection_px=t.rms_reprojection_px,
        iterations=t.iterations,
        homography=None if out.homography is None else out.homography.tolist(),
        points=[
            TriangulatedPoint(id=p.id, xyz=xyz[k], cov=cov[k], corrected_px=corr[k])
            for k, p in enumerate(req.points)
        ],
    )
