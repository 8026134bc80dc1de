"""RFC 9457 problem details for every error the service returns."""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from app.observability import request_id_of
from app.routes import allowed_methods
from app.services.errors import (
    BusyError,
    ConflictError,
    InternalError,
    JobInterruptedError,
    LibraryError,
    NotFoundError,
    QueueFullError,
    ServiceError,
)
from geodesy.exceptions import GeodesyError

log = logging.getLogger("geodesy.errors")

PROBLEM_TYPE = "https://geodesy.invalid/problems/"
MEDIA_TYPE = "application/problem+json"


class ProblemError(Exception):
    """An HTTP-level error of the edge (routers, API keys, health) to answer with a
    problem document; the services raise :class:`~app.services.errors.ServiceError`."""

    def __init__(self, status: int, title: str, detail: str, **extra: Any) -> None:
        super().__init__(detail)
        self.status, self.title, self.detail, self.extra = status, title, detail, extra


STATUS: dict[type[ServiceError], int] = {
    NotFoundError: 404,
    ConflictError: 409,
    QueueFullError: 429,
    BusyError: 503,
    JobInterruptedError: 500,
    InternalError: 500,
}
"""The HTTP status of each service refusal that is not 422 (the data or request cannot
be used)."""


def problem_of(exc: ServiceError | GeodesyError | ProblemError) -> dict[str, Any]:
    """The members of the problem document of ``exc`` (also stored on a failed job): the
    one place a service refusal or a library error gets its HTTP status."""
    if isinstance(exc, ProblemError):
        return {"title": exc.title, "status": exc.status, "detail": exc.detail, **exc.extra}
    if isinstance(exc, GeodesyError):
        exc = LibraryError.of(exc)
    status = next((STATUS[c] for c in type(exc).__mro__ if c in STATUS), 422)
    return {"title": exc.title, "status": status, "detail": exc.detail, **exc.extra}


def problem_response(
    request: Request, status: int, title: str, detail: str, **extra: Any
) -> JSONResponse:
    slug = title.lower().replace(" ", "-")
    body = {
        "type": PROBLEM_TYPE + slug,
        "title": title,
        "status": status,
        "detail": detail,
        "instance": str(request.url.path),
        **extra,
    }
    headers = {"WWW-Authenticate": "ApiKey"} if status == 401 else None
    return JSONResponse(body, status_code=status, media_type=MEDIA_TYPE, headers=headers)


KeyGuard = Callable[[Request, str | None], "ProblemError | None"]


def install(app: FastAPI, *, guard: KeyGuard) -> None:
    """Register the handlers: service refusals and library errors (:func:`problem_of`),
    validation (422) and HTTP errors, all as problem documents.

    ``guard`` checks the API key of a /v1 request that matched no route.
    """

    @app.exception_handler(ProblemError)
    @app.exception_handler(ServiceError)
    @app.exception_handler(GeodesyError)
    async def _problem(request: Request, exc: Exception) -> JSONResponse:
        assert isinstance(exc, ProblemError | ServiceError | GeodesyError)
        return problem_response(request, **problem_of(exc))

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        errors = [
            {
                "loc": [str(x) for x in e.get("loc", ())],
                "msg": str(e.get("msg", "")),
                "type": str(e.get("type", "")),
            }
            for e in exc.errors()
        ]
        first: dict[str, Any] = errors[0] if errors else {"loc": [], "msg": "invalid request"}
        detail = f"{'.'.join(first['loc'])}: {first['msg']}" if first["loc"] else first["msg"]
        return problem_response(request, 422, "Invalid request", detail, errors=errors)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        titles = {
            400: "Bad request",
            401: "Unauthorized",
            403: "Forbidden",
            404: "Not found",
            405: "Method not allowed",
            409: "Conflict",
            413: "Content too large",
            429: "Too many requests",
        }
        if exc.status_code in (404, 405) and request.url.path.startswith("/v1"):
            # no route ran, so no key was checked: unknown /v1 paths are guarded too
            problem = guard(request, request.headers.get("x-api-key"))
            if problem is not None:
                return problem_response(request, **problem_of(problem))
        response = problem_response(
            request, exc.status_code, titles.get(exc.status_code, "Error"), str(exc.detail)
        )
        response.headers.update(exc.headers or {})
        if exc.status_code == 405:  # every method of the path (Starlette names one route's)
            response.headers["Allow"] = ", ".join(allowed_methods(app, request.url.path))
        return response

    @app.exception_handler(Exception)
    async def _internal(request: Request, exc: Exception) -> JSONResponse:
        # the client learns only the request id; the log has the traceback under it
        request_id = request_id_of(request.state)
        log.error("internal error in request %s", request_id, exc_info=exc)
        response = problem_response(
            request,
            500,
            "Internal error",
            f"internal error; quote request id {request_id}",
            request_id=request_id,
        )
        response.headers["X-Request-ID"] = request_id
        # the server drops the connection after an error it did not expect: say so, or a
        # keep-alive client's next request on it fails too
        response.headers["Connection"] = "close"
        return response
