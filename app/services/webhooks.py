"""Webhook deliveries: where they may go, how they are signed, how they are sent.

**Targets.** An ``http`` or ``https`` URL without user information whose host resolves
only to public addresses: not loopback, link-local (``169.254.169.254``, a cloud's
metadata service), private, shared, multicast, reserved or unspecified, in IPv4 or IPv6
(IPv4-mapped included), unless the operator's allow-list
(``GEODESY_WEBHOOK_ALLOW_NETWORKS``, CIDRs) admits the address. Checked when a network is
created (a ``422``) and again at every delivery after the name is resolved; the
connection then goes to the very address that was checked, so a name that resolves
elsewhere the second time (DNS rebinding) cannot redirect it. Numeric forms such as
``http://2130706433/`` resolve to what they mean and are judged by it. Redirects are not
followed (a ``3xx`` is a failed attempt).

**Payload.** JSON ``{"delivery_id", "network": {"id", "name"}, "alert": {...}}`` with the
headers ``X-Geodesy-Delivery`` (the alert's id: the same on every retry, so a receiver
drops duplicates by it) and ``X-Geodesy-Signature: t=UNIX_SECONDS,v1=HEX``, where ``HEX``
is HMAC-SHA256 under the network's webhook secret of ``f"{t}.".encode() + body``; a
receiver recomputes it and rejects old timestamps (:func:`signature`).
"""

from __future__ import annotations

import hashlib
import hmac
import http.client
import ipaddress
import json
import socket
import ssl
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any
from urllib.parse import urlsplit

IPNetwork = ipaddress.IPv4Network | ipaddress.IPv6Network
TIMEOUT_S = 5.0
"""Connect and read timeout of one delivery attempt."""


class WebhookTargetError(ValueError):
    """A webhook URL that may not be called, and why."""


def allowed_networks(text: str) -> tuple[IPNetwork, ...]:
    """The operator's allow-list: comma-separated CIDRs (``"127.0.0.1/32,10.1.0.0/16"``).

    Raises
    ------
    ValueError
        An entry that is not a network.
    """
    return tuple(
        ipaddress.ip_network(p.strip(), strict=False) for p in text.split(",") if p.strip()
    )


@dataclass(frozen=True)
class Target:
    """A checked webhook URL: where to connect (the checked address) and what to ask."""

    scheme: str
    host: str
    port: int
    address: str
    path: str


def check_target(url: str, allow: Sequence[IPNetwork] = ()) -> Target:
    """Resolve ``url``'s host and check every address it resolves to.

    Raises
    ------
    WebhookTargetError
        Not http(s), user information in the URL, a name that does not resolve, or an
        address that is not public and not allowed; the message says which.
    """
    parts = urlsplit(url)
    if parts.scheme not in ("http", "https") or not parts.hostname:
        raise WebhookTargetError(f"{url[:80]!r}: an http or https URL with a host is needed")
    if parts.username is not None or parts.password is not None:
        raise WebhookTargetError("a webhook URL may not carry a user name or password")
    try:
        port = parts.port or (443 if parts.scheme == "https" else 80)
    except ValueError:
        raise WebhookTargetError(f"{url[:80]!r}: the port is not a number") from None
    try:
        found = socket.getaddrinfo(parts.hostname, port, type=socket.SOCK_STREAM)
    except (OSError, UnicodeError) as err:
        raise WebhookTargetError(f"{parts.hostname!r} does not resolve ({err})") from None
    addresses = sorted({str(info[4][0]) for info in found})
    for text in addresses:
        ip = ipaddress.ip_address(text.split("%")[0])
        mapped = getattr(ip, "ipv4_mapped", None)
        judged = mapped or ip
        if any(judged in net for net in allow):
            continue
        if not judged.is_global or judged.is_multicast:
            raise WebhookTargetError(
                f"{parts.hostname!r} resolves to {judged}, which is not a public address "
                "(loopback, link-local, private, shared, multicast or reserved); an operator "
                "can allow it with GEODESY_WEBHOOK_ALLOW_NETWORKS"
            )
    path = parts.path or "/"
    return Target(parts.scheme, parts.hostname, port, addresses[0],
                  path + (f"?{parts.query}" if parts.query else ""))  # fmt: skip


def signature(secret: str, body: bytes, timestamp: int) -> str:
    """The ``X-Geodesy-Signature`` header of ``body`` sent at ``timestamp`` (Unix s)."""
    mac = hmac.new(secret.encode(), f"{timestamp}.".encode() + body, hashlib.sha256)
    return f"t={timestamp},v1={mac.hexdigest()}"


def deliver(
    url: str,
    payload: dict[str, Any],
    *,
    secret: str,
    delivery_id: str,
    allow: Sequence[IPNetwork] = (),
) -> str | None:
    """One delivery attempt: None on a 2xx answer, else what went wrong (for the alert:
    a refused target, no answer, a non-HTTP answer, a redirect, an HTTP status)."""
    body = json.dumps({"delivery_id": delivery_id, **payload}).encode()
    try:
        target = check_target(url, allow)
        conn = _connection(target)
        try:
            conn.request(
                "POST",
                target.path,
                body=body,
                headers={
                    "Content-Type": "application/json",
                    "User-Agent": "geodesy-webhook",
                    "X-Geodesy-Delivery": delivery_id,
                    "X-Geodesy-Signature": signature(secret, body, int(time.time())),
                },
            )
            response = conn.getresponse()
            response.read(65536)
        finally:
            conn.close()
    except WebhookTargetError as err:
        return f"refused: {err}"[:300]
    except (OSError, http.client.HTTPException) as err:  # no answer, or not HTTP
        return f"{type(err).__name__}: {err}"[:300]
    if 200 <= response.status < 300:
        return None
    if 300 <= response.status < 400:
        return f"HTTP {response.status}: redirects are not followed"
    return f"HTTP {response.status}"


def _connection(target: Target) -> http.client.HTTPConnection:
    """A connection to the checked address, asking for the URL's host (TLS: its name)."""
    if target.scheme == "https":
        return _PinnedHTTPS(target.host, target.port, target.address)
    return _PinnedHTTP(target.host, target.port, target.address)


class _PinnedHTTP(http.client.HTTPConnection):
    def __init__(self, host: str, port: int, address: str) -> None:
        super().__init__(host, port, timeout=TIMEOUT_S)
        self._address = address

    def connect(self) -> None:
        self.sock = socket.create_connection((self._address, self.port), TIMEOUT_S)


class _PinnedHTTPS(http.client.HTTPSConnection):
    def __init__(self, host: str, port: int, address: str) -> None:
        super().__init__(host, port, timeout=TIMEOUT_S, context=ssl.create_default_context())
        self._address = address

    def connect(self) -> None:
        sock = socket.create_connection((self._address, self.port), TIMEOUT_S)
        self.sock = self._context.wrap_socket(sock, server_hostname=self.host)  # type: ignore[attr-defined]
