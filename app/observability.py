"""Logs and metrics: one log line per request (with its id), job events, Prometheus metrics.

``GEODESY_LOG_LEVEL`` (default INFO) and ``GEODESY_LOG_FORMAT`` (``text`` or ``json``,
one JSON object per line) configure the ``geodesy`` loggers. Every response carries
``X-Request-ID`` (the client's, when it sent a sane one); a 500 names only that id,
and the log has the traceback under it.
"""

from __future__ import annotations

import json
import logging
import re
import sys
import time
import uuid
from typing import Any

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.routes import template_of

log = logging.getLogger("geodesy.requests")
_REQUEST_ID = re.compile(r"[A-Za-z0-9._-]{1,64}")
LOG_FIELDS = ("request_id", "method", "route", "status", "duration_ms", "job", "worker")


class JsonFormatter(logging.Formatter):
    """One JSON object per line: time, level, logger, message, the request fields, traceback."""

    def format(self, record: logging.LogRecord) -> str:
        out: dict[str, Any] = {
            "time": self.formatTime(record, "%Y-%m-%dT%H:%M:%S%z"),
            "level": record.levelname,
            "logger": record.name,
            "message": record.getMessage(),
        }
        out.update({k: getattr(record, k) for k in LOG_FIELDS if hasattr(record, k)})
        if record.exc_info:
            out["traceback"] = self.formatException(record.exc_info)
        return json.dumps(out)


def configure_logging(level: str, fmt: str) -> None:
    """Send the ``geodesy`` loggers to stderr at ``level``, as text or JSON lines."""
    logger = logging.getLogger("geodesy")
    logger.setLevel(level.upper())
    if not any(getattr(h, "_geodesy", False) for h in logger.handlers):
        stream = logging.StreamHandler(sys.stderr)
        stream._geodesy = True  # type: ignore[attr-defined]
        logger.addHandler(stream)
        logger.propagate = False
    for handler in logger.handlers:
        handler.setFormatter(
            JsonFormatter()
            if fmt == "json"
            else logging.Formatter("%(asctime)s %(levelname)s %(name)s %(message)s")
        )


class Metrics:
    """The Prometheus metrics of one app (a registry of its own: tests build many apps)."""

    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        self.requests = Counter(
            "geodesy_requests_total",
            "HTTP requests by method, route and status.",
            ["method", "route", "status"],
            registry=self.registry,
        )
        self.latency = Histogram(
            "geodesy_request_duration_seconds",
            "HTTP request duration (s) by method and route.",
            ["method", "route"],
            registry=self.registry,
            buckets=(0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30),
        )
        self.jobs = Gauge(
            "geodesy_jobs", "Jobs in the database by state.", ["state"], registry=self.registry
        )
        self.ingested = Counter(
            "geodesy_datasets_ingested_total",
            "Datasets stored by uploads (and sample loading) in this process.",
            registry=self.registry,
        )


class RequestLog:
    """ASGI middleware: request id, one log line and the metrics of every HTTP request."""

    def __init__(self, app: ASGIApp, *, metrics: Metrics) -> None:
        self.app, self.metrics = app, metrics

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        sent = dict(scope.get("headers", [])).get(b"x-request-id", b"").decode("latin-1")
        request_id = sent if _REQUEST_ID.fullmatch(sent) else uuid.uuid4().hex
        scope.setdefault("state", {})["request_id"] = request_id
        start = time.perf_counter()
        status = 500

        async def send_with_id(message: Message) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = message["status"]
                headers = [*message.get("headers", []), (b"x-request-id", request_id.encode())]
                message = {**message, "headers": headers}
            await send(message)

        try:
            await self.app(scope, receive, send_with_id)
        finally:
            elapsed = time.perf_counter() - start
            route = template_of(scope["app"], scope["path"]) if "app" in scope else "unmatched"
            method = scope.get("method", "")
            self.metrics.requests.labels(method, route, str(status)).inc()
            self.metrics.latency.labels(method, route).observe(elapsed)
            log.info(
                "%s %s %d %.1f ms",
                method,
                route,
                status,
                1e3 * elapsed,
                extra={
                    "request_id": request_id,
                    "method": method,
                    "route": route,
                    "status": status,
                    "duration_ms": round(1e3 * elapsed, 2),
                },
            )


def request_id_of(scope_state: Any) -> str:
    """The id :class:`RequestLog` gave the request (``"-"`` outside one)."""
    return str(getattr(scope_state, "request_id", "-"))
