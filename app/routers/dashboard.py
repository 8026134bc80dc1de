"""The monitoring dashboard (a static page that reads the /v1 API) and the front page."""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter
from fastapi.responses import FileResponse, HTMLResponse

STATIC = Path(__file__).resolve().parent.parent / "static"
router = APIRouter(include_in_schema=False)

FRONT = """<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>geodesy</title></head>
<body style="font-family:sans-serif;margin:2em"><h1>geodesy</h1>
<ul><li><a href="/dashboard">Monitoring dashboard</a></li>
<li><a href="/docs">API documentation</a> (<a href="/openapi.json">OpenAPI</a>)</li></ul>
</body></html>"""


@router.get("/")
def front() -> HTMLResponse:
    return HTMLResponse(FRONT)


@router.get("/dashboard")
def dashboard() -> FileResponse:
    return FileResponse(STATIC / "dashboard.html", media_type="text/html")
