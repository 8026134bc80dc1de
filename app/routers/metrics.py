"""GET /metrics: Prometheus text exposition (requests, latency, jobs by state, ingests)."""

from __future__ import annotations

from fastapi import APIRouter, Request, Response
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest
from sqlalchemy import func, select

from app.db import Job

router = APIRouter(tags=["health"])
JOB_STATES = ("queued", "running", "succeeded", "failed")


@router.get(
    "/metrics",
    summary="Prometheus metrics of this process (jobs: of the whole database)",
    response_class=Response,
    responses={200: {"content": {CONTENT_TYPE_LATEST: {}}, "description": "Prometheus text"}},
)
def get_metrics(request: Request) -> Response:
    metrics = request.app.state.metrics
    with request.app.state.db.session() as s:
        counts = dict(s.execute(select(Job.state, func.count()).group_by(Job.state)).all())
    for state in JOB_STATES:
        metrics.jobs.labels(state).set(counts.get(state, 0))
    return Response(generate_latest(metrics.registry), media_type=CONTENT_TYPE_LATEST)
