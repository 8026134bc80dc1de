"""Request-size and body-time limits enforced while the body streams in (ASGI middleware)."""

from __future__ import annotations

import asyncio
import json
import re
from typing import Any
from urllib.parse import unquote_plus

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.errors import MEDIA_TYPE, PROBLEM_TYPE


class _TooLargeError(Exception):
    pass


class _TooSlowError(Exception):
    pass


class BodySizeLimit:
    """413 as soon as a body exceeds its limit (``upload_bytes`` multipart, else ``body_bytes``);
    408 when the next part of a body takes longer than ``read_timeout_s`` to arrive, or the
    whole body longer than ``total_timeout_s``.

    The declared Content-Length is checked first; the bytes actually received
    are counted as they arrive, so an over-long chunked upload is cut off
    without being read to the end, and a client that stops sending half-way holds
    its connection for at most ``read_timeout_s``; one that trickles its body a byte at a
    time (each part in time) for at most ``total_timeout_s``.
    """

    def __init__(
        self,
        app: ASGIApp,
        *,
        upload_bytes: int,
        body_bytes: int,
        read_timeout_s: float = 30.0,
        total_timeout_s: float = 300.0,
    ) -> None:
        self.app, self.upload_bytes, self.body_bytes = app, upload_bytes, body_bytes
        self.read_timeout_s, self.total_timeout_s = read_timeout_s, total_timeout_s

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = {k.decode().lower(): v.decode() for k, v in scope.get("headers", [])}
        multipart = headers.get("content-type", "").startswith("multipart/")
        limit = self.upload_bytes if multipart else self.body_bytes
        declared = headers.get("content-length")
        if declared is not None and declared.isdigit() and int(declared) > limit:
            detail = f"the request body exceeds the limit of {limit} bytes"
            await reject(scope, send, 413, "Content too large", detail)
            return
        received = 0
        exceeded = False
        started = False
        body_done = False
        slow = ""
        deadline = asyncio.get_running_loop().time() + self.total_timeout_s

        async def counting_receive() -> Message:
            nonlocal received, exceeded, body_done, slow
            if body_done:  # later calls wait for the disconnect: no time limit
                return await receive()
            left = deadline - asyncio.get_running_loop().time()
            try:
                message = await asyncio.wait_for(receive(), min(self.read_timeout_s, left))
            except TimeoutError:
                exceeded = True
                slow = (
                    f"the request body stalled for more than {self.read_timeout_s:g} s"
                    if left > self.read_timeout_s
                    else f"the request body took more than {self.total_timeout_s:g} s in all"
                )
                raise _TooSlowError from None
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                body_done = not message.get("more_body", False)
                if received > limit:
                    exceeded = True
                    raise _TooLargeError
            return message

        async def guarded_send(message: Message) -> None:
            # The framework may turn our exception into its own error response (FastAPI
            # answers 400 "error parsing the body"): replace that by the 413 or 408.
            nonlocal started
            if exceeded:
                if not started and message["type"] == "http.response.start":
                    started = True
                    await rejection()
                return
            started = started or message["type"] == "http.response.start"
            await send(message)

        async def rejection() -> None:
            if slow:
                await reject(scope, send, 408, "Request timeout", slow)
            else:
                detail = f"the request body exceeds the limit of {limit} bytes"
                await reject(scope, send, 413, "Content too large", detail)

        try:
            await self.app(scope, counting_receive, guarded_send)
        except (_TooSlowError, _TooLargeError):
            if not started:
                await rejection()


_CONTROL = re.compile(r"[\x00-\x1f\x7f]")


class PrintableTarget:
    """400 for a path or query (decoded) that holds a control character: a NUL cannot
    reach PostgreSQL (it answered 500), and no id or name of the service holds one."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "http":
            query = unquote_plus(scope.get("query_string", b"").decode("latin-1"))
            if _CONTROL.search(scope.get("path", "")) or _CONTROL.search(query):
                detail = "the path or query holds a control character"
                await reject(scope, send, 400, "Bad request", detail)
                return
        await self.app(scope, receive, send)


async def reject(scope: Scope, send: Send, status: int, title: str, detail: str) -> None:
    """Answer with a problem document from ASGI middleware (before any route runs)."""
    body: dict[str, Any] = {
        "type": PROBLEM_TYPE + title.lower().replace(" ", "-"),
        "title": title,
        "status": status,
        "detail": detail,
        "instance": scope.get("path", ""),
    }
    data = json.dumps(body).encode()
    headers = [
        (b"content-type", MEDIA_TYPE.encode()),
        (b"content-length", str(len(data)).encode()),
    ]
    if status == 408:
        headers.append((b"connection", b"close"))
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": data})
