"""API keys: required on every /v1 endpoint when configured, compared in constant time."""

from __future__ import annotations

import hmac
from typing import Annotated, Any

from fastapi import Depends, Request
from fastapi.security import APIKeyHeader

from app.errors import ProblemError

api_key_header = APIKeyHeader(
    name="X-API-Key", auto_error=False, description="API key of the client."
)


def api_key_problem(request: Request, key: str | None) -> ProblemError | None:
    """401 without a key, 403 with a wrong one; None when it is valid or none is configured."""
    keys: tuple[str, ...] = request.app.state.api_keys
    if not keys:
        return None
    if key is None:
        return ProblemError(401, "Unauthorized", "this endpoint needs an X-API-Key header")
    # compare against every key so that the time does not depend on which one matches
    matches = [hmac.compare_digest(key.encode(), k.encode()) for k in keys]
    if not any(matches):
        return ProblemError(403, "Forbidden", "the API key is not valid")
    return None


async def require_api_key(
    request: Request, key: Annotated[str | None, Depends(api_key_header)]
) -> None:
    """The dependency of every guarded route."""
    problem = api_key_problem(request, key)
    if problem is not None:
        raise problem


async def known_query_only(request: Request) -> None:
    """422 for a query parameter the route does not declare (a typo is not ignored)."""
    route = request.scope.get("route")
    dependant = getattr(route, "dependant", None)
    if dependant is None:
        return
    declared = {p.alias for p in _query_params(dependant)}
    unknown = sorted(set(request.query_params) - declared)
    if unknown:
        raise ProblemError(
            422,
            "Invalid request",
            f"unknown query parameter {unknown[0]!r}; this endpoint takes {sorted(declared)}",
            field=unknown[0],
        )


def _query_params(dependant: Any) -> list[Any]:
    out = list(dependant.query_params)
    for sub in dependant.dependencies:
        out += _query_params(sub)
    return out
