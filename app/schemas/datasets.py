"""Uploaded datasets and references to them."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from app.schemas.common import EpochText, List3, List3x3, Model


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


class DatasetStationOut(Model):
    id: str
    xyz_m: List3 = Field(description="ECEF position (m).")
    cov_m2: List3x3 = Field(description="Its covariance (m^2).")
    epoch: float | None = Field(description="Epoch of the position (decimal year); null: none.")


class DatasetStationsOut(Model):
    """A page of a dataset's stations (``format=json``)."""

    frame: str | None
    total: int = Field(description="Stations of the dataset (at the epoch asked for).")
    next_cursor: str | None = Field(description="The next page's cursor; null: the last page.")
    stations: list[DatasetStationOut]


class PointGeometry(Model):
    type: Literal["Point"]
    coordinates: List3 = Field(
        description="Longitude, latitude (degrees, GRS80) and ellipsoidal height (m)."
    )


class StationProperties(Model):
    id: str
    frame: str | None
    epoch: float | None = Field(description="Decimal year; null: none.")
    x_m: float = Field(description="ECEF x (m).")
    y_m: float = Field(description="ECEF y (m).")
    z_m: float = Field(description="ECEF z (m).")
    sigma_xyz_m: List3 = Field(description="Standard deviations of x, y, z (m).")


class StationFeature(Model):
    type: Literal["Feature"]
    geometry: PointGeometry
    properties: StationProperties


class DatasetStationsGeoJSON(Model):
    """A page of a dataset's stations as a GeoJSON FeatureCollection (``format=geojson``)."""

    type: Literal["FeatureCollection"]
    features: list[StationFeature]
    next_cursor: str | None = Field(description="The next page's cursor; null: the last page.")
