"""HTTP routers: validate, call a service function, return a schema."""

from __future__ import annotations

from typing import TypeVar

from fastapi.responses import JSONResponse

from app.schemas import JobOut

ResultT = TypeVar("ResultT")


def now_or_queued(body: ResultT | JobOut) -> ResultT | JSONResponse:
    """The result (201, the route's status) or, when the work was queued, the job as
    ``202 Accepted`` with ``Location: /v1/jobs/{id}``."""
    if isinstance(body, JobOut):
        location = {"Location": f"/v1/jobs/{body.id}"}
        return JSONResponse(body.model_dump(mode="json"), status_code=202, headers=location)
    return body
