"""POST /v1/triangulation: cameras and correspondences in, 3-D points out."""

from __future__ import annotations

from pydantic import Field, model_validator

from app.schemas.common import Flag, Matrix3, Model, Number, Vector3
from geodesy.limits import MAX_COORDINATE
from geodesy.photogrammetry.triangulation import MAX_SIGMA_PX


class CameraIn(Model):
    rotation: Matrix3 = Field(
        description="R: camera axes (columns) in world coordinates (rotation matrix)."
    )
    centre: Vector3 = Field(
        description="t: lens centre in world coordinates (world units, e.g. m)."
    )
    focal_px: Number = Field(gt=0, description="Focal length (pixels).")


class CorrespondenceIn(Model):
    id: str = Field(min_length=1, max_length=64)
    p1: tuple[Number, Number] = Field(
        description="Image point in camera 1 (pixels from the principal point)."
    )
    p2: tuple[Number, Number] = Field(description="Image point in camera 2 (pixels).")


class PlaneIn(Model):
    normal: Vector3 = Field(description="Unit normal n of the plane (n, X) = d (world).")
    distance: Number = Field(description="d (world units).")


class TriangulationRequest(Model):
    camera1: CameraIn
    camera2: CameraIn
    points: list[CorrespondenceIn] = Field(min_length=1, max_length=100000)
    plane: PlaneIn | None = Field(None, description="Known plane: planar triangulation.")
    estimate_plane: Flag = Field(
        False, description="Estimate the homography and triangulate on it."
    )
    sigma_px: Number = Field(
        1.0,
        gt=0,
        le=MAX_SIGMA_PX,
        description="Image noise per coordinate (pixels) for the covariances.",
    )
    plane_sigma: Number | None = Field(
        None,
        gt=0,
        le=MAX_COORDINATE,
        description=(
            "Uncertainty of the plane along its normal n (world units); plane_sigma^2 n n^T "
            "is added to each planar point's covariance, which otherwise has rank 2 and "
            "cannot feed /v1/similarity. Needs plane or estimate_plane."
        ),
    )

    @model_validator(mode="after")
    def _plane_or_estimate(self) -> TriangulationRequest:
        if self.plane is not None and self.estimate_plane:
            raise ValueError("give a plane or estimate_plane, not both")
        if self.plane_sigma is not None and self.plane is None and not self.estimate_plane:
            raise ValueError("plane_sigma needs a plane or estimate_plane")
        seen: set[str] = set()
        for p in self.points:
            if p.id in seen:
                raise ValueError(f"duplicate point id {p.id!r}")
            seen.add(p.id)
        return self


class TriangulatedPoint(Model):
    id: str
    xyz: Vector3 = Field(description="3-D position (world units).")
    cov: Matrix3 = Field(
        description="Predicted covariance (world units^2), first order in sigma_px."
    )
    corrected_px: tuple[float, float, float, float] = Field(
        description="Corrected x, y, x', y' (pixels)."
    )


class TriangulationResponse(Model):
    mode: str
    rms_reprojection_px: float = Field(
        description="RMS correction per point (pixels), seed 000 eq. 30."
    )
    iterations: int
    homography: Matrix3 | None = Field(description="H used (planar modes), f0-normalised.")
    points: list[TriangulatedPoint] = Field(
        description="Usable as the stations of an epoch in /v1/similarity."
    )
