"""Monitoring networks: creation, references, epochs, alerts, status and series."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, model_validator

from app.schemas.common import AnalysisOptionsIn, EpochText, List3, Model, NullableList3, Number
from app.schemas.similarity import GlobalTestOut
from geodesy.frames import LocalAxes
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
from geodesy.timeseries import NoiseModel

# --- monitoring networks ------------------------------------------------------------------


class LevelsIn(Model):
    warning: Number = Field(gt=0, le=1e6, description="Warning level (mm).")
    alarm: Number = Field(gt=0, le=1e6, description="Alarm level (mm), at least the warning.")

    @model_validator(mode="after")
    def _ordered(self) -> LevelsIn:
        if self.alarm < self.warning:
            raise ValueError("alarm must be at least warning")
        return self


class ThresholdsIn(Model):
    horizontal_mm: LevelsIn = Field(description="Of the horizontal displacement length (mm).")
    vertical_mm: LevelsIn = Field(description="Of the absolute vertical displacement (mm).")

    @classmethod
    def of(cls, t: Thresholds) -> ThresholdsIn:
        return cls(
            horizontal_mm=LevelsIn(warning=t.horizontal_warning_mm, alarm=t.horizontal_alarm_mm),
            vertical_mm=LevelsIn(warning=t.vertical_warning_mm, alarm=t.vertical_alarm_mm),
        )


class TrainingIn(Model):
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


class ReferenceIn(Model):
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


class PersistenceIn(Model):
    """A station enters a higher state when `epochs` of its last `of` epochs reach it, and
    returns to a lower one only when fewer than `epochs` of them do."""

    epochs: int = Field(DEFAULT_PERSISTENCE.epochs, ge=1, le=1000, description="k.")
    of: int = Field(DEFAULT_PERSISTENCE.of, ge=1, le=1000, description="m, at least k.")

    @model_validator(mode="after")
    def _ordered(self) -> PersistenceIn:
        if self.epochs > self.of:
            raise ValueError("epochs must be at most of")
        return self


class NetworkIn(Model):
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


class ReferenceOut(Model):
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


class NetworkOut(Model):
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


class AlertOut(Model):
    station: str
    epoch: float = Field(description="Decimal year of the epoch that changed the state.")
    run_start_epoch: float | None = Field(
        None,
        description="Decimal year of the first of the epochs that decided the change (with "
        "persistence k of m: the first of the k).",
    )
    state: State = Field(description="The station's new held state.")
    previous_state: State = Field(description="Its held state before.")
    displacement_enu_mm: List3 = Field(description="At that epoch (mm; see the network's axes).")
    created: str
    delivery: Literal["none", "pending", "delivered", "failed"] = Field(
        description="The webhook POST of this alert: none (no webhook_url), pending, "
        "delivered, or failed after its retries."
    )
    delivery_attempts: int = 0


class EpochSummary(Model):
    """The analysis of an ingested epoch against the reference epoch."""

    decided: bool
    stable_ids: list[str]
    moved_ids: list[str]
    global_test: GlobalTestOut
    parameters: list[float] = Field(description="tx, ty, tz (m), rx, ry, rz (mas), scale (ppb).")
    sigmas: list[float] = Field(description="Their standard deviations (as `uncertainty` says).")


class EpochIngestOut(Model):
    epoch: float = Field(description="Decimal year.")
    dataset: str = Field(description="Dataset id of the stored epoch.")
    analysis: EpochSummary | None = Field(
        description="null for the reference epoch, and for a training epoch before the model."
    )
    alerts: list[AlertOut]


class SeriesFileOut(Model):
    name: str = Field(description="The file as uploaded or named.")
    station: str | None = Field(None, description="Its station (null: the file failed).")
    records: int = Field(0, description="Records that went into network epochs.")
    error: str | None = Field(None, description="Why the file was left out (nothing of it kept).")


class SeriesImportOut(Model):
    """What a series import did (POST /v1/networks/{id}/series, geodesy monitor import)."""

    align: AlignRule = Field(description="How records became network epochs (day or epoch).")
    files: list[SeriesFileOut]
    epochs: int = Field(description="Network epochs the records make.")
    ingested: int = Field(description="Epochs ingested.")
    skipped: int = Field(description="Epochs the network has already (409), left as they were.")
    failed: list[str] = Field(description="Epochs that could not be analysed, and why.")
    alerts: int = Field(description="Alerts the import raised.")


class StationStatusOut(Model):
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


class EpochParametersOut(Model):
    """What an epoch's analysis keeps: the similarity to the reference and the stable set."""

    parameters: list[float] = Field(description="tx, ty, tz (m), rx, ry, rz (mas), scale (ppb).")
    sigmas: list[float] = Field(description="Their standard deviations (as `uncertainty` says).")
    centroid_displacement_m: List3 = Field(description="Motion of the network's centroid (m).")
    centroid_sigma_m: List3 = Field(description="Its standard deviations (m).")
    stable_ids: list[str]
    moved_ids: list[str]
    decided: bool = Field(description="False: the global test fails on the final stable set.")


class StatusOut(Model):
    reference: ReferenceOut
    reference_epoch: float | None
    latest_epoch: float | None
    axes: LocalAxes | None
    stations: list[StationStatusOut]
    parameters: EpochParametersOut | None = Field(description="Of the latest epoch.")


class SeriesPoint(Model):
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
    state: State = Field(description="Held state (see persistence).")
    raw_state: State | None = Field(None, description="The epoch's own state.")


class ExpectedSeriesOut(Model):
    """Where the network's reference expects the station: its fitted trajectory, mean,
    supplied velocity or reference epoch, with the standard deviation of the expectation
    (the prediction band), at up to 400 epochs over the series."""

    model: ReferenceModelName
    epochs: list[float] = Field(description="Decimal years.")
    offset_enu_mm: list[List3] = Field(
        description="Expected position minus that at the series' first epoch (mm)."
    )
    sigma_enu_mm: list[List3] = Field(description="Its standard deviations (mm), 1 sigma.")


class SeriesOut(Model):
    station: str
    axes: LocalAxes | None
    points: list[SeriesPoint]
    expected: ExpectedSeriesOut | None = Field(
        None, description="The expected position (null: no reference yet, or no model)."
    )


class ParametersPoint(Model):
    epoch: float
    parameters: list[float]
    sigmas: list[float]
    centroid_displacement_m: List3
    centroid_sigma_m: List3


class ParametersOut(Model):
    parameter_names: list[str]
    points: list[ParametersPoint]
