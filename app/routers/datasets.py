"""Uploaded station files."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, File, Form, Query, UploadFile

from app.deps import StoreDep
from app.schemas import DatasetOut
from app.services.datasets import stations_geojson

router = APIRouter(tags=["datasets"])


@router.post(
    "/datasets",
    response_model=DatasetOut,
    status_code=201,
    summary="Upload station files as one dataset",
)
def post_dataset(
    store: StoreDep,
    files: Annotated[
        list[UploadFile], File(description="Station files (SINEX, CSV, tenv3, txyz2, pos).")
    ],
    name: Annotated[str | None, Form(max_length=200, description="Name of the dataset.")] = None,
    format: Annotated[str | None, Form(description="Format; detected when not given.")] = None,
) -> DatasetOut:
    return store.add([(f.filename or "", f.file) for f in files], name=name, format=format)


@router.get("/datasets", response_model=list[DatasetOut], summary="All datasets")
def list_datasets(store: StoreDep) -> list[DatasetOut]:
    return store.list()


@router.get("/datasets/{dataset_id}", response_model=DatasetOut, summary="One dataset")
def get_dataset(dataset_id: str, store: StoreDep) -> DatasetOut:
    return store.get(dataset_id)


@router.get("/datasets/{dataset_id}/stations", summary="Stations as JSON or GeoJSON")
def get_stations(
    dataset_id: str,
    store: StoreDep,
    format: Annotated[
        str, Query(pattern="^(json|geojson)$", description="json or geojson")
    ] = "json",
    epoch: Annotated[
        str | None, Query(description="Epoch of a time series (ISO date or decimal year).")
    ] = None,
) -> dict[str, Any]:
    sset = store.stations(dataset_id, epoch)
    if format == "geojson":
        return stations_geojson(sset)
    return {
        "frame": sset.frame,
        "stations": [
            {
                "id": sid,
                "xyz_m": sset.xyz[k].tolist(),
                "cov_m2": sset.cov[k].tolist(),
                "epoch": float(sset.epochs[k]) if sset.epochs[k] == sset.epochs[k] else None,
            }
            for k, sid in enumerate(sset.ids)
        ],
    }
