"""Monitoring networks: create, ingest epochs, status, time series, parameters, alerts."""

from __future__ import annotations

import json
import tempfile
from functools import partial
from pathlib import Path
from typing import Annotated, Any, cast

from fastapi import APIRouter, Query, Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import PlainTextResponse
from pydantic import ValidationError
from starlette.datastructures import UploadFile

from app.deps import NetworksDep, SettingsDep, StoreDep
from app.errors import ProblemError
from app.schemas import (
    AlertOut,
    EpochIn,
    EpochIngestOut,
    NetworkIn,
    NetworkOut,
    ParametersOut,
    SeriesImportOut,
    SeriesOut,
    StatusOut,
)
from app.services.convert import epoch_to_stations
from app.services.networks import series_csv
from geodesy.exceptions import GeodesyError
from geodesy.io import read_stations
from geodesy.monitoring import ALIGN_RULES, AlignRule
from geodesy.timeseries import SERIES_FORMATS

router = APIRouter(tags=["networks"])
EpochQuery = Annotated[
    float | None, Query(ge=1900, le=2200, description="Decimal year (inclusive bound).")
]
_INGEST_BODY = {
    "requestBody": {
        "required": True,
        "content": {
            # the component (it is also /v1/similarity's): an inline schema with $defs of
            # its own is valid OpenAPI 3.1, but ReDoc resolves every $ref from the root
            "application/json": {"schema": {"$ref": f"#/components/schemas/{EpochIn.__name__}"}},
            "multipart/form-data": {
                "schema": {
                    "type": "object",
                    "required": ["files"],
                    "properties": {
                        "files": {"type": "array", "items": {"type": "string", "format": "binary"}},
                        "epoch": {"type": "string", "description": "Epoch if the file has none."},
                        "format": {"type": "string"},
                    },
                }
            },
        },
    }
}


@router.post("/networks", status_code=201, response_model=NetworkOut, summary="Create a network")
def post_network(req: NetworkIn, networks: NetworksDep) -> NetworkOut:
    return networks.create(req)


@router.get("/networks", response_model=list[NetworkOut], summary="All networks")
def list_networks(networks: NetworksDep) -> list[NetworkOut]:
    return networks.all()


@router.get("/networks/{network_id}", response_model=NetworkOut, summary="One network")
def get_network(network_id: str, networks: NetworksDep) -> NetworkOut:
    return networks.get(network_id)


@router.post(
    "/networks/{network_id}/epochs",
    status_code=201,
    response_model=EpochIngestOut,
    summary="Ingest one epoch (station files, or stations as JSON) and analyse it",
    openapi_extra=_INGEST_BODY,
    responses={409: {"description": "The network has that epoch already."}},
)
async def post_epoch(
    network_id: str,
    request: Request,
    networks: NetworksDep,
    store: StoreDep,
    settings: SettingsDep,
) -> EpochIngestOut:
    content_type = request.headers.get("content-type", "")
    if content_type.startswith("multipart/form-data"):
        form = await request.form()
        files = [f for f in form.getlist("files") if isinstance(f, UploadFile)]
        epoch = form.get("epoch")
        fmt = form.get("format")
        epoch_text = epoch if isinstance(epoch, str) and epoch else None
        uploads = [(f.filename or "", f.file) for f in files]

        def add() -> str:
            name = uploads[0][0] if uploads else "epoch"
            fmt_text = fmt if isinstance(fmt, str) and fmt else None
            return store.add(uploads, name=name, format=fmt_text, network_id=network_id).id

        return await run_in_threadpool(networks.ingest, network_id, add, epoch_text)
    if not content_type.startswith("application/json"):
        raise ProblemError(
            422, "Invalid request", "send multipart/form-data (files) or application/json"
        )
    try:
        body = EpochIn.model_validate(json.loads(await request.body()))
    except RecursionError:  # thousands of nested brackets
        raise ProblemError(422, "Invalid request", "body: JSON nested too deeply") from None
    except (ValueError, ValidationError) as err:
        detail = err.errors()[0]["msg"] if isinstance(err, ValidationError) else str(err)
        raise ProblemError(422, "Invalid request", f"body: {detail}") from None
    sset = epoch_to_stations(body, "epoch", settings.max_stations)

    def add_inline() -> str:
        name = f"epoch-{body.epoch or 'inline'}"
        return store.add_stations(sset, name=name, network_id=network_id).id

    return await run_in_threadpool(networks.ingest, network_id, add_inline, body.epoch)


_SERIES_BODY = {
    "requestBody": {
        "required": True,
        "content": {
            "multipart/form-data": {
                "schema": {
                    "type": "object",
                    "required": ["files"],
                    "properties": {
                        "files": {
                            "type": "array",
                            "items": {"type": "string", "format": "binary"},
                            "description": "Station series, one station a file.",
                        },
                        "format": {
                            "type": "string",
                            "enum": list(SERIES_FORMATS),
                            "description": "Series format (default: detected per file).",
                        },
                        "align": {
                            "type": "string",
                            "enum": list(ALIGN_RULES),
                            "description": "day: one network epoch a UTC day (at noon); "
                            "epoch: records at the same time.",
                        },
                        "positions": {
                            "type": "string",
                            "format": "binary",
                            "description": "Station file with the positions of series of "
                            "displacements only (default: the network's reference epoch).",
                        },
                    },
                }
            }
        },
    }
}


@router.post(
    "/networks/{network_id}/series",
    response_model=SeriesImportOut,
    summary="Import station time series as network epochs (one backfill)",
    openapi_extra=_SERIES_BODY,
)
async def post_series(network_id: str, request: Request, networks: NetworksDep) -> SeriesImportOut:
    if not request.headers.get("content-type", "").startswith("multipart/form-data"):
        raise ProblemError(422, "Invalid request", "send multipart/form-data with 'files'")
    form = await request.form()
    uploads = [f for f in form.getlist("files") if isinstance(f, UploadFile)]
    if not uploads:
        raise ProblemError(
            422, "Invalid request", "no file in the form field 'files'", field="files"
        )
    fmt = _choice(form.get("format"), SERIES_FORMATS, "format")
    align = cast(AlignRule, _choice(form.get("align"), ALIGN_RULES, "align") or "day")
    positions_file = form.get("positions")
    with tempfile.TemporaryDirectory() as tmp:
        files = []
        for k, upload in enumerate(uploads):
            name = Path(upload.filename or f"series-{k}").name
            path = Path(tmp) / f"{k:05d}-{name}"
            path.write_bytes(await upload.read())
            files.append((name, path))
        positions = None
        if isinstance(positions_file, UploadFile):
            name = Path(positions_file.filename or "positions").name
            path = Path(tmp) / f"positions-{name}"
            path.write_bytes(await positions_file.read())
            try:
                positions = read_stations(path)
            except GeodesyError as err:
                detail = str(err).replace(str(path), name)
                raise ProblemError(422, "Invalid file", detail, field="positions") from None
        return await run_in_threadpool(
            partial(networks.import_series, positions=positions, align=align),
            network_id,
            files,
            fmt,
        )


def _choice(value: object, choices: tuple[str, ...], field: str) -> str | None:
    """A form field that is one of ``choices``, or None when absent or empty."""
    if value is None or value == "":
        return None
    if not isinstance(value, str) or value not in choices:
        raise ProblemError(
            422, "Invalid request", f"{field}: expected one of {list(choices)}", field=field
        )
    return value


@router.get("/networks/{network_id}/status", response_model=StatusOut, summary="Station states")
def get_status(network_id: str, networks: NetworksDep) -> StatusOut:
    return networks.status(network_id)


@router.get(
    "/networks/{network_id}/timeseries",
    response_model=SeriesOut,
    summary="One station's displacements from the reference epoch (JSON or CSV)",
    responses={200: {"content": {"text/csv": {}}}},
)
def get_timeseries(
    network_id: str,
    networks: NetworksDep,
    station: Annotated[str, Query(min_length=1, max_length=64)],
    start: EpochQuery = None,
    end: EpochQuery = None,
    format: Annotated[str, Query(pattern="^(json|csv)$")] = "json",
) -> Any:
    series = networks.timeseries(network_id, station, start, end)
    if format == "csv":
        return PlainTextResponse(series_csv(series), media_type="text/csv")
    return Response(series.model_dump_json(), media_type="application/json")


@router.get(
    "/networks/{network_id}/parameters",
    response_model=ParametersOut,
    summary="The similarity parameters of every epoch against the reference",
)
def get_parameters(network_id: str, networks: NetworksDep) -> ParametersOut:
    return networks.parameters(network_id)


@router.get("/networks/{network_id}/alerts", response_model=list[AlertOut], summary="State changes")
def get_alerts(network_id: str, networks: NetworksDep) -> list[AlertOut]:
    return networks.alerts(network_id)
