"""Monitoring networks end to end (in-process service, both databases): 60 daily epochs of
12 stations, one creeping 1.5 mm/day from day 20, one jumping 30 mm at day 40."""

from __future__ import annotations

import json
import time
from dataclasses import replace

import numpy as np
import pytest

from app.services.webhooks import signature
from geodesy.io import read_stations, write_station_csv
from geodesy.monitoring import linear_trend
from tests.app.conftest import DATA, assert_problem
from tests.app.receiver import Receiver
from tests.app.slope import CREEP, DAYS, JUMP, LEVELS, NOISE_ENU_M, SIGMA_ENU_M, T0, truth_enu_m


def _network(client, **extra) -> str:
    body = {
        "name": "slope",
        "options": {"alpha": 1e-4, "detection": "exclusion"},
        "thresholds": LEVELS,
        **extra,
    }
    r = client.post("/v1/networks", json=body)
    assert r.status_code == 201, r.text
    return r.json()["id"]


def _ingest_all(client, epochs) -> str:
    net = _network(client)
    first = client.post(f"/v1/networks/{net}/epochs", json=epochs[0])
    assert first.status_code == 201, first.text
    assert first.json()["analysis"] is None  # the first epoch is the reference
    order = [*range(1, 30), *range(45, DAYS), *range(30, 45)]  # days 30-44 backfilled
    for day in order:
        r = client.post(f"/v1/networks/{net}/epochs", json=epochs[day])
        assert r.status_code == 201, (day, r.text)
    return net


def test_a_network_names_the_creeping_and_the_jumping_station(client, epochs) -> None:
    net = _ingest_all(client, epochs)
    assert_problem(client.post(f"/v1/networks/{net}/epochs", json=epochs[5]), 409, "already")
    info = client.get(f"/v1/networks/{net}").json()
    assert info["epochs"] == DAYS and info["reference_epoch"] == pytest.approx(T0)

    status = client.get(f"/v1/networks/{net}/status").json()
    states = {s["id"]: s for s in status["stations"]}
    assert status["latest_epoch"] == pytest.approx(T0 + 59 / 365.25)
    assert status["axes"] == "enu"
    assert states[CREEP]["state"] == "alarm" and states[JUMP]["state"] == "alarm"
    others = {sid: s["state"] for sid, s in states.items() if sid not in (CREEP, JUMP)}
    assert set(others.values()) == {"ok"}, others
    # the velocity (from sums in SQL) equals a straight line fitted to the served series
    for sid in (CREEP, "S00"):
        pts = client.get(f"/v1/networks/{net}/timeseries", params={"station": sid}).json()
        trend = linear_trend(
            [p["epoch"] for p in pts["points"]],
            [p["displacement_enu_mm"] for p in pts["points"]],
            [p["sigma_enu_mm"] for p in pts["points"]],
        )
        np.testing.assert_allclose(
            states[sid]["velocity_enu_mm_per_yr"], trend.velocity_mm_per_yr, rtol=1e-9, atol=1e-9
        )
        np.testing.assert_allclose(
            states[sid]["velocity_sigma_enu_mm_per_yr"], trend.sigma_mm_per_yr, rtol=1e-9
        )

    # the series agree with the simulated motion within 3 sigma
    for sid in (CREEP, JUMP, "S00"):
        series = client.get(f"/v1/networks/{net}/timeseries", params={"station": sid}).json()
        assert len(series["points"]) == DAYS - 1
        epochs_yr = [p["epoch"] for p in series["points"]]
        assert epochs_yr == sorted(epochs_yr)  # ordered by epoch despite the backfill
        k = int(sid[1:])
        for p in series["points"]:
            day = round((p["epoch"] - T0) * 365.25)
            truth = 1e3 * truth_enu_m(day)[k]
            err = np.abs(np.array(p["displacement_enu_mm"]) - truth)
            # the reference epoch's own noise is in every point: sigma of a difference
            assert np.all(err < 3 * np.array(p["sigma_enu_mm"]) + 3 * 1e3 * SIGMA_ENU_M), (sid, day)

    alerts = client.get(f"/v1/networks/{net}/alerts").json()
    assert {a["station"] for a in alerts} == {CREEP, JUMP}, alerts
    jump = [a for a in alerts if a["station"] == JUMP]
    # the default persistence, 3 of 5: alarmed at the third epoch of the jump, which the
    # alert says began at day 40 (days 30-44 came as a backfill: decided again)
    assert jump[0]["state"] == "alarm" and round((jump[0]["epoch"] - T0) * 365.25) == 42
    assert round((jump[0]["run_start_epoch"] - T0) * 365.25) == 40
    creep = [a for a in alerts if a["station"] == CREEP]
    assert [a["state"] for a in creep][-1] == "alarm"
    assert creep[0]["previous_state"] == "ok"
    assert all(a["epoch"] > T0 + 20 / 365.25 for a in creep)  # nothing before the creep
    # the days the creep, seen from the noisy reference epoch, reaches 10 and 20 mm (26.7
    # and 33.3 but for the reference epoch's own noise, which stays in every displacement)
    k = int(CREEP[1:])
    seen = [1e3 * np.hypot(*(truth_enu_m(d)[k] - NOISE_ENU_M[0][k])[:2]) for d in range(DAYS)]
    day_of = {a["state"]: round((a["epoch"] - T0) * 365.25) for a in creep}
    crossing = next(d for d in range(DAYS) if seen[d] >= 20.0)
    assert abs(day_of["alarm"] - (crossing + 2)) <= 2, day_of  # 3 of 5: two epochs later
    start_of = {a["state"]: round((a["run_start_epoch"] - T0) * 365.25) for a in creep}
    assert abs(start_of["alarm"] - crossing) <= 2, start_of
    if "warning" in day_of:  # significance may come after the warning level is passed
        assert day_of["warning"] >= next(d for d in range(DAYS) if seen[d] >= 10.0) - 2

    params = client.get(f"/v1/networks/{net}/parameters").json()
    assert len(params["points"]) == DAYS - 1 and len(params["parameter_names"]) == 7
    csv_text = client.get(
        f"/v1/networks/{net}/timeseries", params={"station": JUMP, "format": "csv"}
    ).text
    assert (
        csv_text.splitlines()[0]
        == "epoch_year,de_mm,dn_mm,du_mm,sigma_e_mm,sigma_n_mm,sigma_u_mm,state"
    )
    assert len(csv_text.splitlines()) == DAYS


def test_files_epochs_and_bad_files(client, datasets, tmp_path) -> None:
    net = _network(client, reference={"dataset": datasets["sinex/istanbul_1997-10.snx"]})
    path = DATA / "sinex" / "istanbul_1998-03.snx"
    r = client.post(f"/v1/networks/{net}/epochs", files=[("files", (path.name, path.read_bytes()))])
    assert r.status_code == 201, r.text
    out = r.json()
    assert out["analysis"] is not None and out["epoch"] == pytest.approx(1998.2, abs=0.1)
    before_alerts = client.get(f"/v1/networks/{net}/alerts").json()
    n_datasets = len(client.get("/v1/datasets").json())
    bad = b"station,x_m,y_m,z_m\nA,1,2\n"
    r = client.post(f"/v1/networks/{net}/epochs", files=[("files", ("bad.csv", bad))])
    assert_problem(r, 422, "bad.csv")
    no_epoch = replace(read_stations(DATA / "istanbul_1998-03.csv"), epochs=np.full(5, np.nan))
    write_station_csv(no_epoch, tmp_path / "e.csv")
    csv_no_epoch = (tmp_path / "e.csv").read_bytes()
    r = client.post(f"/v1/networks/{net}/epochs", files=[("files", ("e.csv", csv_no_epoch))])
    assert_problem(r, 422, "gives no epoch")
    r = client.post(
        f"/v1/networks/{net}/epochs",
        files=[("files", ("e.csv", csv_no_epoch))],
        data={"epoch": "1998.2"},
    )
    assert_problem(r, 409, "already")  # the same epoch as the SINEX file
    assert len(client.get("/v1/datasets").json()) == n_datasets  # nothing left behind
    assert client.get(f"/v1/networks/{net}/alerts").json() == before_alerts
    assert client.get(f"/v1/networks/{net}").json()["epochs"] == 2
    assert_problem(client.get("/v1/networks/nope/status"), 404)
    bad_levels = {**LEVELS, "vertical_mm": {"warning": 50, "alarm": 40}}
    r = client.post("/v1/networks", json={"name": "x", "thresholds": bad_levels})
    assert_problem(r, 422, "alarm must be at least warning")


def _wait_delivery(client, net: str, timeout_s: float = 30.0) -> list[dict]:
    deadline = time.monotonic() + timeout_s
    while True:
        alerts = client.get(f"/v1/networks/{net}/alerts").json()
        if alerts and all(a["delivery"] in ("delivered", "failed") for a in alerts):
            return alerts
        assert time.monotonic() < deadline, alerts
        time.sleep(0.05)


@pytest.mark.parametrize(
    ("fail", "delivery", "attempts"),
    [(1, "delivered", {1, 2}), (99, "failed", {3})],  # the receiver fails its first `fail`
)
def test_alerts_go_to_the_webhook_with_retries(
    app_client, epochs, fail: int, delivery: str, attempts: set[int]
) -> None:
    receiver = Receiver(fail)
    try:
        settings = {"webhook_allow_networks": "127.0.0.1/32"}  # the receiver is on loopback
        with app_client(webhook_attempts=3, webhook_backoff_s=0.05, **settings) as client:
            # 1 of 1: the epoch with the motion alerts at once
            created = client.post(
                "/v1/networks",
                json={
                    "name": "slope",
                    "options": {"alpha": 1e-4, "detection": "exclusion"},
                    "thresholds": LEVELS,
                    "webhook_url": receiver.url,
                    "persistence": {"epochs": 1, "of": 1},
                },
            ).json()
            net, secret = created["id"], created["webhook_secret"]
            assert client.get(f"/v1/networks/{net}").json()["webhook_secret"] is None  # once
            client.post(f"/v1/networks/{net}/epochs", json=epochs[0])
            started = time.monotonic()
            r = client.post(f"/v1/networks/{net}/epochs", json=epochs[45])  # both moved
            assert r.status_code == 201, r.text
            assert time.monotonic() - started < 5  # the delivery does not hold the ingest
            assert {a["delivery"] for a in r.json()["alerts"]} == {"pending"}
            alerts = _wait_delivery(client, net)
    finally:
        receiver.close()
    assert {a["station"] for a in alerts} == {CREEP, JUMP}
    assert {a["delivery"] for a in alerts} == {delivery}
    assert {a["delivery_attempts"] for a in alerts} == attempts
    posted = {p["alert"]["station"] for p in receiver.received}
    assert posted == {CREEP, JUMP} and all(p["network"]["id"] == net for p in receiver.received)
    # each POST is signed with the network's secret, and carries its alert's id: the same
    # on every retry of that alert, another for the other alert
    ids: dict[str, set[str]] = {}
    for headers, body in receiver.raw:
        t = int(headers["X-Geodesy-Signature"].split(",")[0][2:])
        assert headers["X-Geodesy-Signature"] == signature(secret, body, t)
        assert abs(time.time() - t) < 120
        payload = json.loads(body)
        assert headers["X-Geodesy-Delivery"] == payload["delivery_id"]
        ids.setdefault(payload["alert"]["station"], set()).add(payload["delivery_id"])
    assert all(len(v) == 1 for v in ids.values()) and len(set.union(*ids.values())) == 2


@pytest.mark.slow
def test_a_network_survives_a_restart_of_a_real_server(tmp_path, epochs) -> None:
    import httpx

    from tests.app.server import Server

    data_dir = tmp_path / "var"
    server = Server(data_dir)
    try:
        with httpx.Client(base_url=server.url, timeout=60) as c:
            net = _network(c)
            for day in range(12):
                assert c.post(f"/v1/networks/{net}/epochs", json=epochs[day]).status_code == 201
            before = {
                "status": c.get(f"/v1/networks/{net}/status").json(),
                "series": c.get(f"/v1/networks/{net}/timeseries", params={"station": CREEP}).json(),
                "alerts": c.get(f"/v1/networks/{net}/alerts").json(),
                "parameters": c.get(f"/v1/networks/{net}/parameters").json(),
            }
    finally:
        server.stop()
    server = Server(data_dir)
    try:
        with httpx.Client(base_url=server.url, timeout=60) as c:
            after = {
                "status": c.get(f"/v1/networks/{net}/status").json(),
                "series": c.get(f"/v1/networks/{net}/timeseries", params={"station": CREEP}).json(),
                "alerts": c.get(f"/v1/networks/{net}/alerts").json(),
                "parameters": c.get(f"/v1/networks/{net}/parameters").json(),
            }
            broken = c.post(f"/v1/networks/{net}/epochs", files=[("files", ("x.csv", b"nope\n"))])
            unchanged = c.get(f"/v1/networks/{net}/status").json()
    finally:
        server.stop()
    assert after == before
    assert broken.status_code == 422 and "x.csv" in broken.json()["detail"]
    assert unchanged == before["status"]
