"""Request and response models; every field description states its unit."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    Strict,
    create_model,
    model_validator,
)

from geodesy.epochs import EPOCH_RANGE_YEARS, parse_epoch
from geodesy.limits import MAX_COORDINATE
from geodesy.monitoring import (
    DEFAULT_NOISE,
    DEFAULT_PERSISTENCE,
    DEFAULT_THRESHOLDS,
    AlignRule,
    ReferenceModelName,
    State,
    Thresholds,
    TrainingWindow,
)
from geodesy.options import (
    AnalysisOptions,
    EstimationOptions,
    OptionField,
    SimilarityOptions,
    option_fields,
)
from geodesy.photogrammetry.triangulation import MAX_SIGMA_PX
from geodesy.timeseries import NoiseModel

# strict scalars: no numeric strings, no booleans as numbers (ints are fine as floats)
Number = Annotated[float, Strict()]
Integer = Annotated[int, Strict()]
Flag = Annotated[bool, Strict()]
Vector3 = tuple[Number, Number, Number]
Matrix3 = tuple[Vector3, Vector3, Vector3]
List3 = Annotated[list[float], Field(min_length=3, max_length=3)]  # output vectors (built in bulk)
NullableList3 = Annotated[list[float | None], Field(min_length=3, max_length=3)]
List3x3 = Annotated[list[List3], Field(min_length=3, max_length=3)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", ser_json_inf_nan="null")


def _valid_epoch(text: str) -> str:
    parse_epoch(text)  # EpochError (a ValueError) names the problem
    return text


EpochText = Annotated[
    str,
    Field(
        min_length=1,
        max_length=40,
        description=f"ISO date or decimal year, between {EPOCH_RANGE_YEARS[0]:g} and "
        f"{EPOCH_RANGE_YEARS[1]:g}.",
    ),
    AfterValidator(_valid_epoch),
]
FrameName = Annotated[
    str,
    Field(min_length=1, max_length=32, pattern=r"^[\x21-\x7e]+$", description="e.g. ITRF2014."),
]


class Problem(BaseModel):
    """An RFC 9457 problem document (``application/problem+json``)."""

    model_config = ConfigDict(extra="allow")
    type: str = Field(description="URI of the problem type.")
    title: str
    status: int = Field(description="The HTTP status code.")
    detail: str = Field(description="What went wrong, naming the field, file, line or station.")
    instance: str = Field(description="The request path.")


def _problem(description: str) -> dict[str, Any]:
    return {
        "description": description,
        "content": {"application/problem+json": {"schema": Problem.model_json_schema()}},
    }


COMMON_ERRORS: dict[int | str, dict[str, Any]] = {
    400: _problem("The body is not valid JSON or multipart form data."),
    401: _problem("No API key (the service has keys)."),
    403: _problem("The API key is not valid."),
    404: _problem("No such resource."),
    405: _problem("Method not allowed (the Allow header lists the methods)."),
    408: _problem("The request body did not arrive in time."),
    413: _problem("The request body is over the size limit."),
    422: _problem("Invalid request or data; the detail names the field, file, line or station."),
    429: _problem("The job queue is full; retry later."),
    500: _problem("Internal error: only a request id, which the server log has."),
}
"""Error responses every route may give, declared in the OpenAPI document."""


class StationIn(_Model):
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


class EpochIn(_Model):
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


def _strict(f: OptionField) -> Any:
    """The option's type with strict scalars (bounds and choices kept)."""
    if f.kind is tuple:
        return Vector3 | None if f.nullable else Vector3
    if f.kind in (bool, int, float):
        return Annotated[f.annotation, Strict()]
    return f.annotation


def _options_model(cls: type, name: str, doc: str) -> type[_Model]:
    """A request model with one field per option of the library's options class ``cls``.

    Names, types, bounds, defaults and descriptions all come from
    :mod:`geodesy.options`, so the service states no default of its own.
    """
    definitions: dict[str, Any] = {
        f.name: (_strict(f), Field(f.default, description=f.doc)) for f in option_fields(cls)
    }
    return create_model(name, __base__=_Model, __doc__=doc, **definitions)


# mypy cannot see the fields of a model built at run time; the classes below are real
# pydantic models (FastAPI and the OpenAPI document see every field).
EstimationOptionsIn: Any = _options_model(
    EstimationOptions, "EstimationOptionsIn", "Estimation options (geodesy.EstimationOptions)."
)
AnalysisOptionsIn: Any = _options_model(
    AnalysisOptions, "AnalysisOptionsIn", "Analysis options (geodesy.AnalysisOptions)."
)
SimilarityOptionsIn: Any = _options_model(
    SimilarityOptions,
    "SimilarityOptionsIn",
    "Options of POST /v1/similarity (geodesy.SimilarityOptions: no detection unless asked).",
)


class SimilarityRequest(SimilarityOptionsIn):
    source: EpochIn = Field(description="Epoch 1 (from).")
    target: EpochIn = Field(description="Epoch 2 (to); stations matched to source by id.")


class EllipseOut(_Model):
    semi_major_m: float = Field(description="1-sigma semi-major axis (m).")
    semi_minor_m: float = Field(description="1-sigma semi-minor axis (m).")
    azimuth_deg: float = Field(description="Azimuth of the major axis, clockwise from North (deg).")
    semi_major_95_m: float = Field(description="95 % semi-major axis (m).")
    semi_minor_95_m: float = Field(description="95 % semi-minor axis (m).")


class StationOut(_Model):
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


class GlobalTestOut(_Model):
    statistic: float
    distribution: str
    dof: int
    critical_value: float
    p_value: float
    alpha: float
    passed: bool
    variance_factor: float = Field(description="2J / dof (dimensionless).")


class SimilarityResponse(_Model):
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
    axes: Literal["enu", "xyz"] = Field(
        "enu",  # analyses stored before the field existed were all reported as E, N, U
        description=(
            "What the stations' *_enu_m components are: enu = East, North, Up (geocentric "
            "input); xyz = the input's own x, y, z axes (a local, e.g. photogrammetric, frame)."
        ),
    )
    stations: list[StationOut]
    notes: list[str] = Field(default_factory=list, description="What reading and pairing did.")


class DatasetOut(_Model):
    id: str
    name: str
    format: str
    files: list[str] = Field(description="Original file names.")
    n_stations: int
    station_ids: list[str]
    epoch: float | None = Field(description="Mean epoch (decimal year); null for time series.")
    frame: str | None
    created: str
    notes: list[str] = Field(default_factory=list)


class DatasetRef(_Model):
    dataset: str = Field(
        min_length=1, max_length=64, pattern=r"^[0-9A-Za-z_-]+$", description="Dataset id."
    )
    epoch: EpochText | None = Field(
        None, description="Epoch to read (ISO date or decimal year); required for time series."
    )


class AnalysisRequest(AnalysisOptionsIn):
    source: DatasetRef
    target: DatasetRef


JobState = Literal["queued", "running", "succeeded", "failed"]


class JobOut(_Model):
    id: str
    kind: str
    state: JobState
    progress: float = Field(description="Fraction done, 0..1.")
    attempts: int = Field(
        0, description="Times a worker claimed the job (more than 1: a worker died and it re-ran)."
    )
    error: dict[str, Any] | None = Field(None, description="The problem document of a failure.")
    result_url: str | None = None


class AnalysisOut(_Model):
    id: str
    result: SimilarityResponse


class BatchRequest(EstimationOptionsIn):
    reference: DatasetRef = Field(description="The reference epoch (from).")
    epochs: list[DatasetRef] = Field(min_length=1, max_length=10000, description="Epochs (to).")


class BatchRow(_Model):
    dataset: str
    epoch: float | None = Field(description="Epoch of the target (decimal year).")
    n_stations: int
    parameters: list[float] | None = Field(
        description="tx, ty, tz (m), rx, ry, rz (mas), scale change (ppb)."
    )
    sigmas: list[float] | None
    variance_factor: float | None
    error: str | None = None


class BatchOut(_Model):
    id: str
    parameter_names: list[str]
    rows: list[BatchRow]


class CameraIn(_Model):
    rotation: Matrix3 = Field(
        description="R: camera axes (columns) in world coordinates (rotation matrix)."
    )
    centre: Vector3 = Field(
        description="t: lens centre in world coordinates (world units, e.g. m)."
    )
    focal_px: Number = Field(gt=0, description="Focal length (pixels).")


class CorrespondenceIn(_Model):
    id: str = Field(min_length=1, max_length=64)
    p1: tuple[Number, Number] = Field(
        description="Image point in camera 1 (pixels from the principal point)."
    )
    p2: tuple[Number, Number] = Field(description="Image point in camera 2 (pixels).")


class PlaneIn(_Model):
    normal: Vector3 = Field(description="Unit normal n of the plane (n, X) = d (world).")
    distance: Number = Field(description="d (world units).")


class TriangulationRequest(_Model):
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


class TriangulatedPoint(_Model):
    id: str
    xyz: Vector3 = Field(description="3-D position (world units).")
    cov: Matrix3 = Field(
        description="Predicted covariance (world units^2), first order in sigma_px."
    )
    corrected_px: tuple[float, float, float, float] = Field(
        description="Corrected x, y, x', y' (pixels)."
    )


class TriangulationResponse(_Model):
    mode: str
    rms_reprojection_px: float = Field(
        description="RMS correction per point (pixels), seed 000 eq. 30."
    )
    iterations: int
    homography: Matrix3 | None = Field(description="H used (planar modes), f0-normalised.")
    points: list[TriangulatedPoint] = Field(
        description="Usable as the stations of an epoch in /v1/similarity."
    )


# --- monitoring networks ------------------------------------------------------------------


class LevelsIn(_Model):
    warning: Number = Field(gt=0, le=1e6, description="Warning level (mm).")
    alarm: Number = Field(gt=0, le=1e6, description="Alarm level (mm), at least the warning.")

    @model_validator(mode="after")
    def _ordered(self) -> LevelsIn:
        if self.alarm < self.warning:
            raise ValueError("alarm must be at least warning")
        return self


class ThresholdsIn(_Model):
    horizontal_mm: LevelsIn = Field(description="Of the horizontal displacement length (mm).")
    vertical_mm: LevelsIn = Field(description="Of the absolute vertical displacement (mm).")

    @classmethod
    def of(cls, t: Thresholds) -> ThresholdsIn:
        return cls(
            horizontal_mm=LevelsIn(warning=t.horizontal_warning_mm, alarm=t.horizontal_alarm_mm),
            vertical_mm=LevelsIn(warning=t.vertical_warning_mm, alarm=t.vertical_alarm_mm),
        )


class TrainingIn(_Model):
    start: EpochText = Field(description="First epoch of the training window (ISO date).")
    end: EpochText = Field(
        description="Last epoch of the training window (ISO date: through the end of that day)."
    )

    @model_validator(mode="after")
    def _ordered(self) -> TrainingIn:
        self.window()  # raises if start >= end
        return self

    def window(self) -> TrainingWindow:
        """The window; an end given as a date takes in the whole of that day."""
        return TrainingWindow.between(self.start, self.end)


class ReferenceIn(_Model):
    """What every epoch of a network is analysed against (geodesy.monitoring.reference)."""

    model: ReferenceModelName = Field(
        "epoch",
        description="epoch: one reference epoch (dataset, or the first epoch ingested); mean: "
        "each station's weighted mean position over the training window; trajectory: each "
        "station's trajectory (position, velocity, annual and semi-annual terms) fitted over "
        "the training window with the noise model and predicted at every later epoch with "
        "its prediction covariance; velocities: the positions and velocities of a dataset "
        "(a SINEX with VELX/VELY/VELZ for every site, or a station velocity CSV: a station "
        "CSV with epoch, ve/vn/vu_mm_per_yr and se/sn/su_mm_per_yr) propagated to each "
        "epoch with their covariance.",
    )
    dataset: str | None = Field(
        None,
        min_length=1,
        max_length=64,
        pattern=r"^[0-9A-Za-z_-]+$",
        description="Dataset id: the reference epoch (model epoch), the SINEX or station "
        "velocity CSV of positions and velocities (model velocities).",
    )
    epoch: EpochText | None = Field(
        None, description="Epoch to read of the dataset (ISO date or decimal year)."
    )
    training: TrainingIn | None = Field(
        None, description="Training window of the mean and trajectory models (required there)."
    )
    noise: NoiseModel = Field(
        DEFAULT_NOISE,
        description="Noise model of the trajectories (model trajectory); flicker+white by "
        "default: over a short training window a free spectral index is poorly determined.",
    )
    refit_every_days: float | None = Field(
        None,
        ge=1.0,
        le=36525.0,
        description="Re-estimation (models mean and trajectory), days: the model is fitted "
        "again at the first epoch at least this long after its last fit, on all the epochs "
        "before it except those at which a station was held in alarm, and used from there "
        "on. A slow creep that is not yet in alarm is learnt as the station's motion "
        "(geodesy.monitoring.reestimation). null: fitted once, on the training window.",
    )

    @model_validator(mode="after")
    def _consistent(self) -> ReferenceIn:
        fitted = self.model in ("mean", "trajectory")
        if fitted and self.training is None:
            raise ValueError(f"the {self.model} model needs a training window")
        if fitted and self.dataset is not None:
            raise ValueError(f"the {self.model} model is fitted on the epochs: no dataset")
        if not fitted and self.training is not None:
            raise ValueError(f"the {self.model} model has no training window")
        if not fitted and self.refit_every_days is not None:
            raise ValueError(f"the {self.model} model is not fitted: no refit_every_days")
        if self.model == "velocities" and self.dataset is None:
            raise ValueError(
                "the velocities model needs the dataset of a SINEX with velocities or a station "
                "velocity CSV"
            )
        return self


class PersistenceIn(_Model):
    """A station enters a higher state when `epochs` of its last `of` epochs reach it, and
    returns to a lower one only when fewer than `epochs` of them do."""

    epochs: int = Field(DEFAULT_PERSISTENCE.epochs, ge=1, le=1000, description="k.")
    of: int = Field(DEFAULT_PERSISTENCE.of, ge=1, le=1000, description="m, at least k.")

    @model_validator(mode="after")
    def _ordered(self) -> PersistenceIn:
        if self.epochs > self.of:
            raise ValueError("epochs must be at most of")
        return self


class NetworkIn(_Model):
    name: str = Field(
        min_length=1,
        max_length=200,
        pattern=r"^[^\x00-\x1f\x7f]+$",
        description="Name of the network (no control characters).",
    )
    options: AnalysisOptionsIn = Field(
        default_factory=lambda: AnalysisOptionsIn(),
        description="Analysis options of every epoch against its reference.",
    )
    thresholds: ThresholdsIn = Field(
        default_factory=lambda: ThresholdsIn.of(DEFAULT_THRESHOLDS),
        description="Warning and alarm levels (mm); default those of `geodesy monitor init`: "
        f"{DEFAULT_THRESHOLDS.horizontal_warning_mm:g} / "
        f"{DEFAULT_THRESHOLDS.horizontal_alarm_mm:g} horizontal, "
        f"{DEFAULT_THRESHOLDS.vertical_warning_mm:g} / "
        f"{DEFAULT_THRESHOLDS.vertical_alarm_mm:g} vertical.",
    )
    reference: ReferenceIn | None = Field(
        None,
        description="The reference model; without it: model epoch, the first epoch ingested "
        "is the reference.",
    )
    persistence: PersistenceIn = Field(
        default_factory=lambda: PersistenceIn(),
        description="How many of a station's last epochs decide its state (1 of 1: each epoch).",
    )
    webhook_url: str | None = Field(
        None,
        max_length=2000,
        pattern=r"^https?://[^\s]+$",
        description="Alerts are POSTed here as JSON, signed (X-Geodesy-Signature) with an id "
        "(X-Geodesy-Delivery); a public address unless the operator allows others "
        "(app.services.webhooks).",
    )


class ReferenceOut(_Model):
    model: ReferenceModelName
    dataset: str | None = Field(
        None, description="The SINEX or station velocity CSV of the velocities model."
    )
    training_start: float | None = Field(None, description="Decimal year.")
    training_end: float | None = Field(None, description="Decimal year.")
    noise: str | None = Field(None, description="Noise model of the trajectories.")
    refit_every_days: float | None = Field(
        None, description="Re-estimation period, days (null: fitted once)."
    )
    fitted_epoch: float | None = Field(
        None,
        description="The first epoch the model in use applies to (decimal year): the first "
        "after the training window, or that of its latest re-estimation; null: not fitted yet.",
    )


class NetworkOut(_Model):
    id: str
    name: str
    options: dict[str, Any] = Field(description="The analysis options (geodesy.AnalysisOptions).")
    thresholds: ThresholdsIn
    reference_dataset: str | None
    reference_epoch: float | None = Field(description="Decimal year (model epoch).")
    reference: ReferenceOut
    persistence: PersistenceIn
    webhook_url: str | None
    webhook_secret: str | None = Field(
        None,
        description="Key of the webhook's X-Geodesy-Signature (HMAC-SHA256 of 't.' + body): "
        "in the answer to the network's creation only; keep it.",
    )
    epochs: int = Field(description="Epochs ingested, the reference included.")
    created: str


class AlertOut(_Model):
    station: str
    epoch: float = Field(description="Decimal year of the epoch that changed the state.")
    run_start_epoch: float | None = Field(
        None,
        description="Decimal year of the first of the epochs that decided the change (with "
        "persistence k of m: the first of the k).",
    )
    state: str
    previous_state: str
    displacement_enu_mm: List3 = Field(description="At that epoch (mm; see the network's axes).")
    created: str
    delivery: Literal["none", "pending", "delivered", "failed"] = Field(
        description="The webhook POST of this alert: none (no webhook_url), pending, "
        "delivered, or failed after its retries."
    )
    delivery_attempts: int = 0


class EpochSummary(_Model):
    """The analysis of an ingested epoch against the reference epoch."""

    decided: bool
    stable_ids: list[str]
    moved_ids: list[str]
    global_test: GlobalTestOut
    parameters: list[float] = Field(description="tx, ty, tz (m), rx, ry, rz (mas), scale (ppb).")
    sigmas: list[float] = Field(description="Their standard deviations (as `uncertainty` says).")


class EpochIngestOut(_Model):
    epoch: float = Field(description="Decimal year.")
    dataset: str = Field(description="Dataset id of the stored epoch.")
    analysis: EpochSummary | None = Field(
        description="null for the reference epoch, and for a training epoch before the model."
    )
    alerts: list[AlertOut]


class SeriesFileOut(_Model):
    name: str = Field(description="The file as uploaded or named.")
    station: str | None = Field(None, description="Its station (null: the file failed).")
    records: int = Field(0, description="Records that went into network epochs.")
    error: str | None = Field(None, description="Why the file was left out (nothing of it kept).")


class SeriesImportOut(_Model):
    """What a series import did (POST /v1/networks/{id}/series, geodesy monitor import)."""

    align: AlignRule = Field(description="How records became network epochs (day or epoch).")
    files: list[SeriesFileOut]
    epochs: int = Field(description="Network epochs the records make.")
    ingested: int = Field(description="Epochs ingested.")
    skipped: int = Field(description="Epochs the network has already (409), left as they were.")
    failed: list[str] = Field(description="Epochs that could not be analysed, and why.")
    alerts: int = Field(description="Alerts the import raised.")


class StationStatusOut(_Model):
    id: str
    state: State = Field(
        description="Held state (persistence): ok, moved, warning, alarm; no_data (not in the "
        "latest epoch), training (the latest epoch is in the training window), no_model."
    )
    raw_state: State | None = Field(None, description="The latest epoch's own state.")
    reason: str | None = Field(None, description="Why the station has no model (no_model).")
    epoch: float | None = Field(description="Epoch of the station's latest data (decimal year).")
    displacement_enu_mm: NullableList3 = Field(
        description="From the reference epoch (mm), E, N, U (x, y, z for local frames)."
    )
    sigma_enu_mm: NullableList3 = Field(description="Its standard deviations (mm).")
    p_value: float | None
    velocity_enu_mm_per_yr: NullableList3 | None = Field(
        None,
        description="Velocity (mm/yr): of the trajectory model (its noise model), else the "
        "linear trend of the displacements from 3 epochs on; velocity_model says which.",
    )
    velocity_sigma_enu_mm_per_yr: NullableList3 | None = None
    velocity_model: str | None = Field(None, description="Where the velocity comes from.")
    lon_deg: float | None = Field(
        None, description="Longitude of the station's expected position (degrees, GRS80)."
    )
    lat_deg: float | None = Field(
        None, description="Latitude of the station's expected position (degrees, GRS80)."
    )
    plan_m: list[float] | None = Field(
        None,
        description="Plan coordinates of the station's expected position (m): East, North "
        "from the network's centroid (x, y of the coordinates for local frames).",
    )


class StatusOut(_Model):
    reference: ReferenceOut
    reference_epoch: float | None
    latest_epoch: float | None
    axes: Literal["enu", "xyz"] | None
    stations: list[StationStatusOut]
    parameters: dict[str, Any] | None = Field(description="Of the latest epoch.")


class SeriesPoint(_Model):
    epoch: float
    displacement_enu_mm: List3 = Field(
        description="Deviation from the station's expected position (its reference epoch, "
        "mean or trajectory) after the network's similarity (mm)."
    )
    sigma_enu_mm: List3
    position_enu_mm: NullableList3 | None = Field(
        None,
        description="The station's position in the network's datum, mm from its expected "
        "position at the series' first epoch: the expected position plus the deviation "
        "(null when the reference has no model of the station).",
    )
    state: str = Field(description="Held state (see persistence).")
    raw_state: str | None = Field(None, description="The epoch's own state.")


class ExpectedSeriesOut(_Model):
    """Where the network's reference expects the station: its fitted trajectory, mean,
    supplied velocity or reference epoch, with the standard deviation of the expectation
    (the prediction band), at up to 400 epochs over the series."""

    model: ReferenceModelName
    epochs: list[float] = Field(description="Decimal years.")
    offset_enu_mm: list[List3] = Field(
        description="Expected position minus that at the series' first epoch (mm)."
    )
    sigma_enu_mm: list[List3] = Field(description="Its standard deviations (mm), 1 sigma.")


class SeriesOut(_Model):
    station: str
    axes: Literal["enu", "xyz"] | None
    points: list[SeriesPoint]
    expected: ExpectedSeriesOut | None = Field(
        None, description="The expected position (null: no reference yet, or no model)."
    )


class ParametersPoint(_Model):
    epoch: float
    parameters: list[float]
    sigmas: list[float]
    centroid_displacement_m: List3
    centroid_sigma_m: List3


class ParametersOut(_Model):
    parameter_names: list[str]
    points: list[ParametersPoint]


class SeriesNoiseOut(_Model):
    model: str = Field(description="Noise model of the fit.")
    spectral_index: float = Field(description="Power-law index kappa (-1 flicker, -2 random walk).")
    spectral_index_sigma: float = Field(description="Its standard deviation (0 when fixed).")
    powerlaw_amplitude_mm_per_yr_pow: float = Field(
        description="Power-law amplitude, mm/yr^(-kappa/4) (Williams 2003)."
    )
    white_mm: float = Field(description="White-noise standard deviation, mm.")


class SeriesComponentOut(_Model):
    component: Literal["east", "north", "up"]
    parameters_mm: dict[str, float] = Field(
        description="Trajectory parameters by name (position mm, velocity mm/yr, seasonal and "
        "step terms mm), at reference_epoch."
    )
    sigmas_mm: dict[str, float] = Field(description="Their standard deviations, same units.")
    noise: SeriesNoiseOut
    log_likelihood: float = Field(description="Restricted log-likelihood of the component.")
    velocity_dof: float | None = Field(
        None,
        description="Degrees of freedom of the velocity's variance (n - p under white noise, "
        "Satterthwaite's under estimated correlated noise; null: infinite).",
    )


class SeriesStepOut(_Model):
    """A step the search found (geodesy.timeseries.stepsearch.FoundStep)."""

    epoch: float = Field(description="00:00 of the day of the first record after it, decimal year.")
    statistic: float = Field(description="Its drop in the generalised residual sum of squares.")
    size_mm: List3 = Field(description="E, N, U offset, mm.")
    sigma_mm: List3 = Field(description="Their standard deviations, mm.")


class SeriesFitOut(_Model):
    """The trajectory of one station (geodesy.timeseries.document.trajectory_document)."""

    station: str
    noise_model: str
    reference_epoch: float = Field(description="Epoch of the position parameters, decimal year.")
    first_epoch: float = Field(description="Decimal year.")
    last_epoch: float = Field(description="Decimal year.")
    records: int
    axes: list[str] = Field(description="Component order of every vector: east, north, up.")
    velocity_mm_per_yr: List3
    velocity_sigma_mm_per_yr: List3
    velocity_interval95_mm_per_yr: List3 = Field(
        description="Half-widths of the 95 % intervals of the velocity, mm/yr (Student's t "
        "with velocity_dof times the sigma)."
    )
    midas_velocity_mm_per_yr: List3 | None = Field(None, description="MIDAS velocity, mm/yr.")
    midas_velocity_sigma_mm_per_yr: List3 | None = None
    aic: float
    bic: float
    components: list[SeriesComponentOut]
    steps_found: list[SeriesStepOut] | None = Field(
        None, description="The steps the search found, when find_steps was asked (else null)."
    )
    step_penalty: float | None = Field(
        None, description="The statistic a found step had to exceed: 4 ln(records) (BIC)."
    )
    notes: list[str]


class SeriesFitResult(_Model):
    id: str
    result: SeriesFitOut
