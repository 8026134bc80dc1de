"""API keys (required on every /v1 endpoint when configured, compared in constant time)
and the guard against requests a browser is tricked into sending (:class:`BrowserGuard`)."""

from __future__ import annotations

import hmac
from collections.abc import Sequence
from typing import Annotated, Any
from urllib.parse import urlsplit

from fastapi import Depends, Request
from fastapi.security import APIKeyHeader
from starlette.types import ASGIApp, Receive, Scope, Send

from app.errors import ProblemError
from app.limits import reject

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


UNSAFE_METHODS = frozenset({"POST", "PUT", "PATCH", "DELETE"})


class BrowserGuard:
    """What a browser can be made to send on a user's behalf, refused (ASGI middleware).

    * **Host**: the ``Host`` header must name one of ``allowed_hosts`` (``"*"``: any).
      A page on ``evil.example`` whose name an attacker points at 127.0.0.1 (DNS
      rebinding) reaches the service as the same origin, but with ``Host: evil.example``:
      a 400.
    * **Cross-site writes**: ``POST``, ``PUT``, ``PATCH`` and ``DELETE`` with an ``Origin``
      other than the service's own (and not in ``allowed_origins``), or with
      ``Sec-Fetch-Site: cross-site``, are a 403. A form or a ``no-cors`` fetch on another
      site sends both; programs (curl, the CLI, monitoring scripts) send neither and pass.
    """

    def __init__(
        self, app: ASGIApp, *, allowed_hosts: Sequence[str], allowed_origins: Sequence[str]
    ) -> None:
        self.app = app
        self.any_host = "*" in allowed_hosts
        self.hosts = frozenset(h.strip().strip("[]").lower() for h in allowed_hosts)
        self.origins = frozenset(o.strip().rstrip("/").lower() for o in allowed_origins)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        host = headers.get("host", "")
        name = (urlsplit(f"//{host}").hostname or "") if host else ""
        if not self.any_host and name.lower() not in self.hosts:
            detail = (
                f"the Host {host[:100]!r} is not one this service answers to; an operator "
                "sets GEODESY_ALLOWED_HOSTS"
            )
            await reject(scope, send, 400, "Invalid host", detail)
            return
        if scope["method"] in UNSAFE_METHODS:
            origin = headers.get("origin", "").rstrip("/").lower()
            own = f"{scope.get('scheme', 'http')}://{host}".lower()
            cross = headers.get("sec-fetch-site", "") == "cross-site"
            if (origin and origin != own and origin not in self.origins) or (
                cross and origin not in self.origins
            ):
                detail = (
                    f"a {scope['method']} from the page at {origin or 'another site'!r} is "
                    "refused (cross-site request); an operator allows an origin with "
                    "GEODESY_ALLOWED_ORIGINS"
                )
                await reject(scope, send, 403, "Cross-origin request", detail)
                return
        await self.app(scope, receive, send)
