"""Uploaded station files."""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
from fastapi import APIRouter, File, Form, Query, Response, UploadFile

from app.deps import StoreDep
from app.errors import ProblemError
from app.schemas import DatasetOut, DatasetStationsGeoJSON, DatasetStationsOut
from app.services.datasets import stations_geojson
from geodesy.epochs import parse_epoch
from geodesy.exceptions import EpochError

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


PageLimit = Annotated[int, Query(ge=1, le=10_000, description="Most items in one page.")]
Cursor = Annotated[
    str | None,
    Query(
        max_length=12,
        pattern=r"^[0-9]+$",
        description="Where the page starts: the next_cursor of the previous page.",
    ),
]


@router.get(
    "/datasets",
    response_model=list[DatasetOut],
    summary="Datasets, oldest first, a page at a time (X-Next-Cursor names the next page)",
)
def list_datasets(
    store: StoreDep, response: Response, limit: PageLimit = 100, cursor: Cursor = None
) -> list[DatasetOut]:
    start = int(cursor or 0)
    page = store.list(offset=start, limit=limit + 1)
    if len(page) > limit:
        response.headers["X-Next-Cursor"] = str(start + limit)
    return page[:limit]


@router.get("/datasets/{dataset_id}", response_model=DatasetOut, summary="One dataset")
def get_dataset(dataset_id: str, store: StoreDep) -> DatasetOut:
    return store.get(dataset_id)


@router.get(
    "/datasets/{dataset_id}/stations",
    response_model=DatasetStationsOut | DatasetStationsGeoJSON,
    summary="Stations as JSON or GeoJSON, a page at a time (next_cursor, X-Next-Cursor)",
)
def get_stations(
    dataset_id: str,
    store: StoreDep,
    response: Response,
    format: Annotated[
        str, Query(pattern="^(json|geojson)$", description="json or geojson")
    ] = "json",
    epoch: Annotated[
        str | None,
        Query(
            min_length=1,
            max_length=40,
            description="Epoch of a time series (ISO date or decimal year).",
        ),
    ] = None,
    limit: PageLimit = 1000,
    cursor: Cursor = None,
) -> dict[str, Any]:  # validated once, against response_model
    if epoch is not None:
        try:
            parse_epoch(epoch)
        except EpochError as err:
            raise ProblemError(422, "Invalid request", str(err), field="epoch") from None
    sset = store.stations(dataset_id, epoch)
    start = int(cursor or 0)
    page = sset.subset(sset.ids[start : start + limit])
    next_cursor = str(start + limit) if start + limit < len(sset) else None
    if next_cursor is not None:
        response.headers["X-Next-Cursor"] = next_cursor
    if format == "geojson":
        return {**stations_geojson(page), "next_cursor": next_cursor}
    return {
        "frame": page.frame,
        "total": len(sset),
        "next_cursor": next_cursor,
        "stations": [
            {
                "id": sid,
                "xyz_m": page.xyz[k].tolist(),
                "cov_m2": page.cov[k].tolist(),
                "epoch": float(page.epochs[k]) if np.isfinite(page.epochs[k]) else None,
            }
            for k, sid in enumerate(page.ids)
        ],
    }
