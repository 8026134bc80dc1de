"""Analyses and batches of stored datasets, and the jobs that run them."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field

from app.schemas.common import AnalysisOptionsIn, EstimationOptionsIn, Model
from app.schemas.datasets import DatasetRef
from app.schemas.similarity import SimilarityResponse


class AnalysisRequest(AnalysisOptionsIn):
    source: DatasetRef
    target: DatasetRef


JobState = Literal["queued", "running", "succeeded", "failed"]


class JobOut(Model):
    id: str
    kind: str
    state: JobState
    progress: float = Field(description="Fraction done, 0..1.")
    attempts: int = Field(
        0, description="Times a worker claimed the job (more than 1: a worker died and it re-ran)."
    )
    error: dict[str, Any] | None = Field(None, description="The problem document of a failure.")
    result_url: str | None = None


class AnalysisOut(Model):
    id: str
    result: SimilarityResponse


class BatchRequest(EstimationOptionsIn):
    reference: DatasetRef = Field(description="The reference epoch (from).")
    epochs: list[DatasetRef] = Field(min_length=1, max_length=10000, description="Epochs (to).")


class BatchRow(Model):
    dataset: str
    epoch: float | None = Field(description="Epoch of the target (decimal year).")
    n_stations: int
    parameters: list[float] | None = Field(
        description="tx, ty, tz (m), rx, ry, rz (mas), scale change (ppb)."
    )
    sigmas: list[float] | None
    variance_factor: float | None
    error: str | None = None


class BatchOut(Model):
    id: str
    parameter_names: list[str]
    rows: list[BatchRow]
