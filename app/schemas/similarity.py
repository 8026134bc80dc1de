"""POST /v1/similarity: inline epochs in, the similarity and the station records out."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from app.schemas.common import (
    EpochText,
    FrameName,
    List3,
    List3x3,
    Matrix3,
    Model,
    NullableList3,
    Number,
    SimilarityOptionsIn,
    Vector3,
)
from geodesy.frames import LocalAxes


class StationIn(Model):
    """One station of an epoch: ECEF position with a covariance or sigmas + correlations."""

    id: str = Field(min_length=1, max_length=64, description="Station id, unique in the epoch.")
    xyz: Vector3 = Field(description="ECEF X, Y, Z (m).")
    cov: Matrix3 | None = Field(None, description="3x3 covariance of X, Y, Z (m^2).")
    sigma: Vector3 | None = Field(None, description="Standard deviations of X, Y, Z (m).")
    corr: Vector3 | None = Field(None, description="Correlations XY, XZ, YZ (dimensionless).")

    @model_validator(mode="after")
    def _one_covariance(self) -> StationIn:
        if self.cov is not None and self.sigma is not None:
            raise ValueError(f"station {self.id!r}: give either cov or sigma (+ corr), not both")
        if self.cov is None and self.sigma is not None and self.corr is None:
            object.__setattr__(self, "corr", (0.0, 0.0, 0.0))
        return self


class EpochIn(Model):
    stations: list[StationIn] = Field(min_length=1, description="The stations of this epoch.")
    epoch: EpochText | None = Field(None, description="Epoch: ISO date or decimal year.")
    frame: FrameName | None = Field(None, description="Reference frame, e.g. ITRF2014.")
    full_cov: list[list[Number]] | None = Field(
        None,
        description="The epoch's full (3n, 3n) covariance (m^2) in the order of `stations` "
        "(x, y, z of each in turn), with the correlations between stations; the stations "
        "then give no cov or sigma of their own.",
    )

    @model_validator(mode="after")
    def _covariances(self) -> EpochIn:
        for s in self.stations:
            own = s.cov is not None or s.sigma is not None
            if own and self.full_cov is not None:
                raise ValueError(f"station {s.id!r}: give full_cov or per-station covariances")
            if not own and self.full_cov is None:
                raise ValueError(f"station {s.id!r}: give either cov or sigma (+ corr)")
        return self


class SimilarityRequest(SimilarityOptionsIn):
    source: EpochIn = Field(description="Epoch 1 (from).")
    target: EpochIn = Field(description="Epoch 2 (to); stations matched to source by id.")


class EllipseOut(Model):
    semi_major_m: float = Field(description="1-sigma semi-major axis (m).")
    semi_minor_m: float = Field(description="1-sigma semi-minor axis (m).")
    azimuth_deg: float = Field(description="Azimuth of the major axis, clockwise from North (deg).")
    semi_major_95_m: float = Field(description="95 % semi-major axis (m).")
    semi_minor_95_m: float = Field(description="95 % semi-minor axis (m).")


class StationOut(Model):
    id: str
    xyz_m: List3 = Field(description="ECEF position at epoch 1 (m).")
    stable: bool = Field(description="In the stable set the similarity is fitted to.")
    moved: bool = Field(description="Detected as moved.")
    significant: bool = Field(description="Station test p-value below alpha.")
    residual_ecef_m: List3 = Field(description="target - (S source + t), ECEF (m).")
    displacement_enu_m: List3 = Field(description="The same in local East, North, Up (m).")
    sigma_enu_m: List3 = Field(description="Its standard deviations E, N, U (m).")
    covariance_enu_m2: List3x3 = Field(description="Its covariance in E, N, U (m^2).")
    ellipse: EllipseOut
    statistic: float = Field(description="Station test statistic (chi2 or F).")
    dof: float = Field(description="Its degrees of freedom (numerator).")
    p_value: float
    w_enu: NullableList3 = Field(description="Baarda w-tests E, N, U.")
    redundancy_enu: NullableList3 = Field(
        description="Redundancy numbers E, N, U (null outside the fit)."
    )
    mdb_enu_m: NullableList3 = Field(
        description="Minimal detectable displacement E, N, U (m), power 0.8."
    )


class GlobalTestOut(Model):
    """The test that all stations follow one similarity (geodesy.GlobalTest)."""

    statistic: float = Field(
        description="2J (chi^2 form) or 2J / f / sigma0^2 (F form), dimensionless."
    )
    distribution: str = Field(description='"chi2(f)" or "F(f, f0)".')
    dof: int = Field(description="f = 3n - m: 3 per station less the parameters.")
    critical_value: float = Field(description="Quantile 1 - alpha of the distribution.")
    p_value: float
    alpha: float = Field(description="Significance level of the test.")
    passed: bool = Field(description="p_value >= alpha: no evidence against one similarity.")
    variance_factor: float = Field(description="2J / dof (dimensionless).")


class SimilarityResponse(Model):
    """The result; field names as in geodesy.SimilarityResult."""

    method: str
    model: str
    uncertainty: str
    covariance_model: Literal["blocks", "full"] = Field(
        description="Whether the fit used per-station 3x3 blocks only or the full covariances "
        "(cross-station and cross-epoch correlations)."
    )
    parameter_names: list[str] = Field(description="Order and units of covariance/sigmas.")
    parameters: list[float] = Field(
        description="tx, ty, tz (m), rx, ry, rz (mas), scale change (ppb)."
    )
    translation: Vector3 = Field(
        description="Translation at the origin (m), position-vector convention."
    )
    scale: float = Field(description="Scale factor (dimensionless).")
    scale_change_ppb: float = Field(description="(scale - 1) * 1e9 (ppb).")
    rotation_matrix: Matrix3
    rotation_vector_mas: Vector3 = Field(description="Rotation vector (mas).")
    rotation_axis: Vector3 = Field(description="Unit rotation axis.")
    rotation_angle_deg: float = Field(description="Rotation angle (deg).")
    rotation_angle_sigma_deg: float | None = Field(description="Its standard deviation (deg).")
    covariance: list[list[float]] = Field(
        description="7x7 covariance in the order of parameter_names (m, mas, ppb)."
    )
    sigmas: list[float] = Field(description="Standard deviations (m, mas, ppb).")
    centroid: Vector3 = Field(description="Source centroid (m).")
    centroid_displacement: Vector3 = Field(description="Motion of the centroid (m).")
    centroid_form_parameters: list[float] = Field(
        description="Molodensky-Badekas: centroid dX, dY, dZ (m), rx, ry, rz (mas), scale (ppb)."
    )
    centroid_form_covariance: list[list[float]] = Field(
        description="Its 7x7 covariance (m, mas, ppb)."
    )
    cost: float = Field(description="J = 1/2 sum e^T W e (dimensionless).")
    dof: int
    variance_factor: float
    iterations: int
    converged: bool
    cost_trace: list[float]
    proj_pipeline: str = Field(description="PROJ string reproducing the transformation.")
    global_test: GlobalTestOut
    detection: str
    decided: bool
    stable_ids: list[str]
    moved_ids: list[str]
    history: list[str]
    axis_labels: list[str] = Field(
        ["E", "N", "U"],
        description="Names of the three components of the stations' *_enu_m fields, in order.",
    )
    axes: LocalAxes = Field(
        "enu",  # analyses stored before the field existed were all reported as E, N, U
        description=(
            "What the stations' *_enu_m components are: enu = East, North, Up (geocentric "
            "input); xyz = the input's own x, y, z axes (a local, e.g. photogrammetric, frame)."
        ),
    )
    stations: list[StationOut]
    notes: list[str] = Field(default_factory=list, description="What reading and pairing did.")
