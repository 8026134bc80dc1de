"""Two clients ingesting one network at once, against a real server with 2 worker
processes, on SQLite and PostgreSQL: the network's alerts, states, series and velocities
equal those of the same epochs posted one by one, in 3 rounds (one station changing
state at every epoch); the same epoch from two clients at once is one 201 and one 409."""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import numpy as np
import pytest

from geodesy.frames import ecef2enu_matrix, ecef2geodetic
from geodesy.samples import synthetic_monitoring_epochs
from geodesy.stations import StationSet
from tests.app.server import Server

FLAPPING = "S10"
LEVELS = {
    "horizontal_mm": {"warning": 10, "alarm": 20},
    "vertical_mm": {"warning": 30, "alarm": 60},
}


def _epochs(n: int = 24) -> list[dict]:
    """The sample network's first days, S10 pushed 14 mm East on every other day: with
    persistence 1 of 1 it changes state at every epoch."""
    out = []
    for day, sset in enumerate(synthetic_monitoring_epochs(n)):
        xyz = sset.xyz.copy()
        if day % 2:
            k = sset.ids.index(FLAPPING)
            lon, lat, _ = ecef2geodetic(xyz[k][None])
            xyz[k] += 0.014 * ecef2enu_matrix(lon, lat)[0][0]  # the East unit vector
        out.append(_body(StationSet(sset.ids, xyz, sset.cov, sset.epochs)))
    return out


def _body(sset: StationSet) -> dict:
    return {
        "epoch": repr(float(sset.epochs[0])),
        "stations": [
            {"id": sid, "xyz": sset.xyz[k].tolist(), "cov": sset.cov[k].tolist()}
            for k, sid in enumerate(sset.ids)
        ],
    }


def _network(c: httpx.Client, name: str) -> str:
    body = {
        "name": name,
        "thresholds": LEVELS,
        "options": {"alpha": 0.001},
        "persistence": {"epochs": 1, "of": 1},
    }
    r = c.post("/v1/networks", json=body)
    assert r.status_code == 201, r.text
    return f"/v1/networks/{r.json()['id']}"


def _post_all(url: str, net: str, epochs: list[dict]) -> list[int]:
    with httpx.Client(base_url=url, timeout=120) as c:
        return [c.post(f"{net}/epochs", json=e).status_code for e in epochs]


def _snapshot(c: httpx.Client, net: str) -> dict:
    alerts = sorted(
        (a["epoch"], a["station"], a["previous_state"], a["state"], a["run_start_epoch"])
        for a in c.get(f"{net}/alerts").json()
    )
    status = c.get(f"{net}/status").json()
    series = c.get(f"{net}/timeseries", params={"station": FLAPPING}).json()["points"]
    return {
        "alerts": alerts,
        "states": [(s["id"], s["state"], s["displacement_enu_mm"]) for s in status["stations"]],
        "velocities": {s["id"]: s["velocity_enu_mm_per_yr"] for s in status["stations"]},
        "series": [(p["epoch"], p["state"], p["displacement_enu_mm"]) for p in series],
        "epochs": c.get(net).json()["epochs"],
    }


@pytest.fixture
def server(tmp_path: Path, database_url):
    """The service (``python -m app``) with 2 worker processes, on both databases."""
    live = Server(
        tmp_path / "var", workers=2, **({"database_url": database_url} if database_url else {})
    )
    yield live
    live.stop()


@pytest.mark.slow
def test_concurrent_ingests_equal_a_sequential_run(server: Server) -> None:
    epochs = _epochs()
    with httpx.Client(base_url=server.url, timeout=120) as c:
        for round_ in range(3):
            sequential = _network(c, f"sequential-{round_}")
            assert set(_post_all(server.url, sequential, epochs)) == {201}
            concurrent = _network(c, f"concurrent-{round_}")
            assert _post_all(server.url, concurrent, epochs[:1]) == [201]  # the reference
            with ThreadPoolExecutor(2) as pool:  # two clients, alternate epochs
                parts = [epochs[1::2], epochs[2::2]]
                codes = pool.map(_post_all, [server.url] * 2, [concurrent] * 2, parts)
                assert {code for part in codes for code in part} == {201}
            a, b = _snapshot(c, sequential), _snapshot(c, concurrent)
            assert len(a["alerts"]) >= len(epochs) - 2  # S05 changes at every epoch
            assert a["alerts"] == b["alerts"] and a["states"] == b["states"]
            assert a["series"] == b["series"] and a["epochs"] == b["epochs"] == len(epochs)
            for sid, v in a["velocities"].items():  # sums in another order: round-off
                np.testing.assert_allclose(b["velocities"][sid], v, rtol=1e-9, atol=1e-9)


@pytest.mark.slow
def test_the_same_epoch_from_two_clients_is_201_and_409(server: Server) -> None:
    epochs = _epochs(4)
    with httpx.Client(base_url=server.url, timeout=120) as c:
        for round_ in range(6):
            net = _network(c, f"race-{round_}")
            start = threading.Barrier(2)

            def post(body: dict, net: str = net, start: threading.Barrier = start) -> int:
                with httpx.Client(base_url=server.url, timeout=120) as own:
                    start.wait()
                    return own.post(f"{net}/epochs", json=body).status_code

            for body in epochs[:2]:  # the reference epoch, then an analysed one
                with ThreadPoolExecutor(2) as pool:
                    assert sorted(pool.map(post, [body, body])) == [201, 409]
            assert c.get(net).json()["epochs"] == 2
