"""Analyses of stored datasets, jobs and batches."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Query, Response
from fastapi.responses import JSONResponse, PlainTextResponse

from app.deps import JobsDep
from app.routers import now_or_queued
from app.schemas import AnalysisOut, AnalysisRequest, BatchOut, BatchRequest, JobOut

router = APIRouter(tags=["analyses"])


@router.post(
    "/analyses",
    status_code=201,
    responses={202: {"model": JobOut, "description": "Large: queued as a job"}},
    response_model=AnalysisOut,
    summary="Analyse two stored datasets (or one time series at two epochs)",
)
def post_analysis(request: AnalysisRequest, jobs: JobsDep) -> AnalysisOut | JSONResponse:
    return now_or_queued(jobs.analysis(request))


@router.get("/analyses/{analysis_id}", response_model=AnalysisOut, summary="A finished analysis")
def get_analysis(analysis_id: str, jobs: JobsDep) -> AnalysisOut:
    return jobs.get_analysis(analysis_id)


@router.get(
    "/analyses/{analysis_id}/displacements.geojson", summary="Arrows and 95 % ellipses for a map"
)
def get_displacements(
    analysis_id: str,
    jobs: JobsDep,
    exaggeration: Annotated[
        float, Query(gt=0, le=1e6, description="Drawn length per metre of displacement.")
    ] = 1000.0,
) -> dict[str, Any]:
    return jobs.displacements_geojson(analysis_id, exaggeration)


@router.get("/jobs/{job_id}", response_model=JobOut, summary="State and progress of a job")
def get_job(job_id: str, jobs: JobsDep) -> JobOut:
    return jobs.job(job_id)


@router.post(
    "/batches",
    status_code=202,
    response_model=JobOut,
    summary="Many epochs against a reference, as a job",
)
def post_batch(request: BatchRequest, jobs: JobsDep, response: Response) -> JobOut:
    job = jobs.batch(request)
    response.headers["Location"] = f"/v1/jobs/{job.id}"
    return job


@router.get("/batches/{batch_id}", response_model=BatchOut, summary="Results of a batch (JSON)")
def get_batch(batch_id: str, jobs: JobsDep) -> BatchOut:
    return jobs.get_batch(batch_id)


@router.get(
    "/batches/{batch_id}/results.csv",
    response_class=PlainTextResponse,
    summary="Results of a batch (CSV)",
)
def get_batch_csv(batch_id: str, jobs: JobsDep) -> PlainTextResponse:
    return PlainTextResponse(jobs.batch_csv(batch_id), media_type="text/csv")
