"""Slow and silent clients against a real server (``python -m app``): a request head sent a
byte at a time, a body trickled in time for each read, connections that say nothing;
each is cut within the documented timeouts, and idle sockets do not lock others out."""

from __future__ import annotations

import socket
import time

import httpx
import pytest

from tests.app.server import Server

LIMITS = {"header_timeout_s": 2, "body_timeout_s": 1.5, "body_total_timeout_s": 3}


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    s = Server(tmp_path_factory.mktemp("slow") / "var", max_connections=40, **LIMITS)
    yield s
    s.stop()


def _connect(server: Server) -> socket.socket:
    sock = socket.create_connection(("127.0.0.1", server.port), timeout=30)
    sock.settimeout(30)
    return sock


def _closed_after(sock: socket.socket, started: float) -> tuple[bytes, float]:
    """What the server sent before closing, and when it closed (s since ``started``)."""
    data = b""
    while chunk := sock.recv(65536):
        data += chunk
    return data, time.monotonic() - started


@pytest.mark.slow
def test_a_silent_connection_is_closed(server: Server) -> None:
    started = time.monotonic()
    data, after = _closed_after(_connect(server), started)
    assert data == b"" and 1.5 < after < 6, after


@pytest.mark.slow
def test_a_head_sent_a_byte_at_a_time_is_cut(server: Server) -> None:
    sock = _connect(server)
    head = b"GET /readyz HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Padding: " + b"a" * 40
    started = time.monotonic()
    try:
        for byte in head:
            sock.send(bytes([byte]))
            time.sleep(0.2)
            if time.monotonic() - started > 10:
                break
    except OSError:  # the server closed it
        pass
    data, after = _closed_after(sock, started)
    assert b"200" not in data and after < 6, (data, after)


@pytest.mark.slow
def test_a_trickled_body_is_answered_408(server: Server) -> None:
    sock = _connect(server)
    body = b'{"source": {"stations": []}, "target": {"stations": []}}' + b" " * 200
    sock.send(
        b"POST /v1/similarity HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
        + f"Content-Length: {len(body)}\r\n\r\n".encode()
    )
    started = time.monotonic()
    try:
        for byte in body:  # a byte every 0.5 s: each read in time, the whole far too slow
            sock.send(bytes([byte]))
            time.sleep(0.5)
            if time.monotonic() - started > 10:
                break
    except OSError:
        pass
    data, after = _closed_after(sock, started)
    assert data.startswith(b"HTTP/1.1 408"), data[:200]
    assert b"took more than 3 s in all" in data and after < 6


@pytest.mark.slow
def test_idle_sockets_do_not_lock_the_service_out(server: Server) -> None:
    idle = [_connect(server) for _ in range(60)]  # more than the 40 connections allowed
    try:
        time.sleep(LIMITS["header_timeout_s"] + 1.5)  # they are closed by then
        r = httpx.get(server.url + "/readyz", timeout=10)
        assert r.status_code == 200 and "server" not in r.headers  # no "server: uvicorn"
    finally:
        for sock in idle:
            sock.close()
