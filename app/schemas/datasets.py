"""Uploaded datasets and references to them."""

from __future__ import annotations

from pydantic import Field

from app.schemas.common import EpochText, Model


class DatasetOut(Model):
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


class DatasetRef(Model):
    dataset: str = Field(
        min_length=1, max_length=64, pattern=r"^[0-9A-Za-z_-]+$", description="Dataset id."
    )
    epoch: EpochText | None = Field(
        None, description="Epoch to read (ISO date or decimal year); required for time series."
    )
