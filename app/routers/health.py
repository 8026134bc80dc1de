"""Liveness and readiness (no API key)."""

from __future__ import annotations

import logging

from fastapi import APIRouter, Request

from app.errors import ProblemError

router = APIRouter(tags=["health"])
log = logging.getLogger("geodesy.app")


@router.get("/healthz", summary="The process is alive")
def healthz() -> dict[str, str]:
    return {"status": "ok"}


@router.get("/readyz", summary="The database and the data directory are usable")
def readyz(request: Request) -> dict[str, str]:
    try:
        request.app.state.db.ping()
    except Exception:
        # the reason (host, port, driver message) goes to the log, not to the client
        log.exception("readiness: the database is not reachable")
        raise ProblemError(503, "Not ready", "the database is not reachable") from None
    if not request.app.state.store.root.is_dir():
        raise ProblemError(503, "Not ready", "the data directory is missing")
    return {"status": "ready"}
