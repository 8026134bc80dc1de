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
from geodesy.exceptions import ConvergenceError, GeodesyError, TimeBudgetError

log = logging.getLogger("geodesy.errors")

PROBLEM_TYPE = "https://geodesy.invalid/problems/"
MEDIA_TYPE = "application/problem+json"


class ProblemError(Exception):
    """An error to answer with a problem document."""

    def __init__(self, status: int, title: str, detail: str, **extra: Any) -> None:
        super().__init__(detail)
        self.status, self.title, self.detail, self.extra = status, title, detail, extra


def problem_fields(exc: ProblemError) -> dict[str, Any]:
    """The members of the problem document of ``exc`` (also stored on a failed job)."""
    return {"title": exc.title, "status": exc.status, "detail": exc.detail, **exc.extra}


def library_problem(exc: GeodesyError) -> dict[str, Any]:
    """A library error as a 422 problem: the library's message names station, file, line
    (and ``option`` the request field that resolves it, when one does)."""
    problem = named_library_problem(type(exc).__name__, str(exc))
    return problem if exc.option is None else {**problem, "option": exc.option}


def named_library_problem(error_type: str, detail: str) -> dict[str, Any]:
    """:func:`library_problem` of an error known by its class name and message (one that
    came back from another process)."""
    titles = {
        ConvergenceError.__name__: "Did not converge",
        TimeBudgetError.__name__: "Over the time budget",
    }
    title = titles.get(error_type, "Invalid data")
    return {"title": title, "status": 422, "detail": detail, "error": error_type}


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
    """Register the handlers: library errors -> 422, validation -> 422, HTTP errors as problems.

    ``guard`` checks the API key of a /v1 request that matched no route.
    """

    @app.exception_handler(ProblemError)
    async def _problem(request: Request, exc: ProblemError) -> JSONResponse:
        return problem_response(request, **problem_fields(exc))

    @app.exception_handler(GeodesyError)
    async def _geodesy(request: Request, exc: GeodesyError) -> JSONResponse:
        return problem_response(request, **library_problem(exc))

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
                return problem_response(request, **problem_fields(problem))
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
