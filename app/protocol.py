"""The HTTP protocol of ``python -m app``: uvicorn's h11 protocol with a deadline for a
request's head.

uvicorn closes a connection that stays idle between requests
(``GEODESY_KEEP_ALIVE_S``), but not one that sends its request line and headers at a byte
a second, or connects and says nothing (slowloris: a thousand such sockets filled
``GEODESY_MAX_CONNECTIONS`` and every other request got 503). Here the head of each
request must arrive within ``GEODESY_HEADER_TIMEOUT_S`` of its first byte (of the
connection, for the first request), or the connection is closed. The body has its own
limits (:class:`app.limits.BodySizeLimit`: per read and in all).
"""

from __future__ import annotations

import asyncio
from typing import Any

import h11
from uvicorn.protocols.http.h11_impl import H11Protocol


class GuardedH11Protocol(H11Protocol):
    """:class:`H11Protocol` that closes a connection whose request head is too slow."""

    def __init__(self, *args: Any, header_timeout_s: float, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.header_timeout_s = header_timeout_s
        self._head_timer: asyncio.TimerHandle | None = None

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._start_head_timer()

    def data_received(self, data: bytes) -> None:
        if self.conn.their_state is h11.IDLE and self._head_timer is None:
            self._start_head_timer()  # the first byte of the next request on this connection
        super().data_received(data)
        if self.conn.their_state is not h11.IDLE:  # the head is in: the body has its limits
            self._stop_head_timer()

    def connection_lost(self, exc: Exception | None) -> None:
        self._stop_head_timer()
        super().connection_lost(exc)

    def _start_head_timer(self) -> None:
        self._head_timer = self.loop.call_later(self.header_timeout_s, self._head_too_slow)

    def _stop_head_timer(self) -> None:
        if self._head_timer is not None:
            self._head_timer.cancel()
            self._head_timer = None

    def _head_too_slow(self) -> None:
        self._head_timer = None
        if not self.transport.is_closing() and self.conn.their_state is h11.IDLE:
            self.logger.info("closing a connection whose request head took too long")
            self.transport.close()
