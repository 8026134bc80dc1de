"""The monitoring dashboard (a static page that reads the /v1 API) and the front page."""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter, Request
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse

STATIC = Path(__file__).resolve().parent.parent / "static"
router = APIRouter(include_in_schema=False)

FRONT = """<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>geodesy</title></head>
<body style="font-family:sans-serif;margin:2em"><h1>geodesy</h1>
<ul><li><a href="/dashboard">Monitoring dashboard</a></li>
<li><a href="/docs">API documentation</a> (<a href="/redoc">ReDoc</a>,
<a href="/openapi.json">OpenAPI</a>)</li></ul>
</body></html>"""


@router.get("/")
def front() -> HTMLResponse:
    return HTMLResponse(FRONT)


@router.get("/dashboard")
def dashboard() -> FileResponse:
    return FileResponse(STATIC / "dashboard.html", media_type="text/html")


@router.get("/dashboard/config.json")
def dashboard_config(request: Request) -> JSONResponse:
    """What the operator configured for the dashboard: the base map's tiles, if any."""
    settings = request.app.state.settings
    return JSONResponse(
        {"tile_url": settings.tile_url, "tile_attribution": settings.tile_attribution}
    )
