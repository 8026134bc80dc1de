"""Liveness and readiness (no API key)."""

from __future__ import annotations

from fastapi import APIRouter, Request
from sqlalchemy import text

from app.errors import ProblemError

router = APIRouter(tags=["health"])


@router.get("/healthz", summary="The process is alive")
def healthz() -> dict[str, str]:
    return {"status": "ok"}


@router.get("/readyz", summary="The database and the data directory are usable")
def readyz(request: Request) -> dict[str, str]:
    try:
        with request.app.state.db.engine.connect() as conn:
            conn.execute(text("SELECT 1"))
    except Exception as err:
        raise ProblemError(503, "Not ready", f"database: {err}") from None
    if not request.app.state.store.root.is_dir():
        raise ProblemError(503, "Not ready", "the data directory is missing")
    return {"status": "ready"}
