"""Webhooks as an attacker would aim them and as a receiver sees them: targets that are
not public refused at creation and at delivery (an operator allow-list admits loopback),
no redirect followed, a non-HTTP listener a failed attempt, signatures verifiable."""

from __future__ import annotations

import ipaddress
import json
import socket
import threading
import time

import pytest

from app.services.webhooks import WebhookTargetError, check_target, deliver, signature
from tests.app.conftest import assert_problem, wait_job
from tests.app.receiver import Receiver

LOOPBACK = (ipaddress.ip_network("127.0.0.1/32"),)
LEVELS = {
    "horizontal_mm": {"warning": 10, "alarm": 20},
    "vertical_mm": {"warning": 30, "alarm": 60},
}


@pytest.mark.parametrize(
    ("url", "fragment"),
    [
        ("http://127.0.0.1:8250/", "127.0.0.1, which is not a public address"),
        ("http://2130706433:8250/", "127.0.0.1, which is not a public address"),  # decimal
        ("http://169.254.169.254/latest/meta-data/", "169.254.169.254"),  # cloud metadata
        ("http://10.1.2.3/", "10.1.2.3"),
        ("http://192.168.0.1/", "192.168.0.1"),
        ("http://100.64.0.1/", "100.64.0.1"),  # shared (carrier-grade NAT)
        ("http://[::1]/", "::1"),
        ("http://[::ffff:127.0.0.1]/", "127.0.0.1"),  # IPv4-mapped
        ("http://224.0.0.1/", "224.0.0.1"),  # multicast
        ("http://0.0.0.0/", "0.0.0.0"),
        ("http://user:secret@93.184.216.34/", "user name or password"),
        ("ftp://93.184.216.34/", "http or https"),
    ],
)
def test_targets_that_are_not_public_are_refused(url: str, fragment: str) -> None:
    with pytest.raises(WebhookTargetError, match=fragment.replace("[", r"\[")):
        check_target(url)


def test_public_addresses_pass_and_the_allow_list_admits_loopback() -> None:
    target = check_target("https://93.184.216.34:8443/hook?x=1")
    assert (target.address, target.port, target.path) == ("93.184.216.34", 8443, "/hook?x=1")
    assert check_target("http://127.0.0.1:9/h", LOOPBACK).address == "127.0.0.1"
    with pytest.raises(WebhookTargetError):
        check_target("http://10.0.0.1/", LOOPBACK)  # the list admits what it names only


def test_a_network_with_such_a_hook_is_refused(client) -> None:
    for url in ("http://127.0.0.1:9/hook", "http://169.254.169.254/", "http://2130706433/"):
        r = client.post(
            "/v1/networks", json={"name": "n", "thresholds": LEVELS, "webhook_url": url}
        )
        assert_problem(r, 422, "not a public address", "GEODESY_WEBHOOK_ALLOW_NETWORKS")
    assert all(n["name"] != "n" for n in client.get("/v1/networks").json())


def test_a_delivery_is_signed_and_redirects_are_not_followed() -> None:
    elsewhere, redirecting = Receiver(), None
    try:
        redirecting = Receiver(99, fail_status=307, location=elsewhere.url)
        payload = {"network": {"id": "n"}, "alert": {"station": "S1"}}
        error = deliver(redirecting.url, payload, secret="k", delivery_id="a1", allow=LOOPBACK)
        assert error == "HTTP 307: redirects are not followed"
        assert len(redirecting.raw) == 1 and elsewhere.raw == []
        assert deliver(elsewhere.url, payload, secret="k", delivery_id="a1", allow=LOOPBACK) is None
        headers, body = elsewhere.raw[0]
        t = int(headers["X-Geodesy-Signature"].split(",")[0][2:])
        assert headers["X-Geodesy-Signature"] == signature("k", body, t)
        assert headers["X-Geodesy-Signature"] != signature("other key", body, t)
        assert json.loads(body) == {"delivery_id": "a1", **payload}
        assert headers["X-Geodesy-Delivery"] == "a1"
        # without the allow-list the same loopback receiver is refused at delivery too
        refused = deliver(elsewhere.url, payload, secret="k", delivery_id="a1")
        assert refused is not None and refused.startswith("refused: ")
        assert len(elsewhere.raw) == 1
    finally:
        elsewhere.close()
        if redirecting is not None:
            redirecting.close()


def test_a_listener_that_does_not_speak_http_is_a_failed_attempt() -> None:
    """A raw TCP service (it got a JSON POST before, and crashed the delivery job)."""
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen()

    def answer() -> None:
        conn, _ = listener.accept()
        conn.recv(65536)
        conn.sendall(b"SSH-2.0-OpenSSH_9.2\r\n")
        conn.close()

    threading.Thread(target=answer, daemon=True).start()
    port = listener.getsockname()[1]
    try:
        error = deliver(
            f"http://127.0.0.1:{port}/", {}, secret="k", delivery_id="x", allow=LOOPBACK
        )
    finally:
        listener.close()
    assert error is not None and error.startswith(("BadStatusLine", "RemoteDisconnected")), error


def test_slow_receivers_hold_no_job_and_fill_no_queue(app_client, epochs) -> None:
    """Deliveries have threads of their own and do not count in the queue limit: while a
    slow receiver holds the delivery thread and more deliveries wait, a batch is accepted
    (it was 429) and finishes at once (it waited behind the deliveries)."""
    slow = Receiver(delay_s=1.5)
    settings = {"webhook_allow_networks": "127.0.0.1/32", "webhook_attempts": 1}
    try:
        with app_client(
            webhook_threads=1, max_concurrent_jobs=1, max_queued_jobs=1, **settings
        ) as c:
            nets = []
            for k in range(3):
                net = c.post("/v1/networks", json={
                    "name": f"slow-{k}", "thresholds": LEVELS, "webhook_url": slow.url,
                    "options": {"alpha": 1e-4}, "persistence": {"epochs": 1, "of": 1},
                }).json()["id"]  # fmt: skip
                c.post(f"/v1/networks/{net}/epochs", json=epochs[0])
                assert c.post(f"/v1/networks/{net}/epochs", json=epochs[45]).status_code == 201
                nets.append(net)
            ids = {d["name"]: d["id"] for d in c.get("/v1/datasets").json()}
            body = {
                "reference": {"dataset": ids["istanbul_1997-10.csv"]},
                "epochs": [{"dataset": ids["istanbul_1998-03.csv"]}],
            }
            started = time.monotonic()
            r = c.post("/v1/batches", json=body)
            assert r.status_code == 202, r.text
            assert wait_job(c, r.json()["id"])["state"] == "succeeded"
            assert time.monotonic() - started < 1.5  # less than one slow delivery
            alerts = [a for n in nets for a in c.get(f"/v1/networks/{n}/alerts").json()]
            assert len(alerts) == 6 and any(a["delivery"] == "pending" for a in alerts)
            deadline = time.monotonic() + 30
            while any(a["delivery"] == "pending" for a in alerts):
                assert time.monotonic() < deadline, alerts
                time.sleep(0.1)
                alerts = [a for n in nets for a in c.get(f"/v1/networks/{n}/alerts").json()]
    finally:
        slow.close()
    assert {a["delivery"] for a in alerts} == {"delivered"}
    assert len(slow.received) == 6
