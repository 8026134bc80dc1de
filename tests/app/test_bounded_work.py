"""Work per request is bounded (issue 22): a synchronous computation past its time budget
is a 422 naming the way to send it (or, for stored datasets, goes on as a job), and a
server stopped while such a request runs exits within the budget."""

from __future__ import annotations

import os
import threading
import time

import httpx
import numpy as np
import pytest

from app.services.similarity import compute
from geodesy.options import AnalysisOptions
from tests.app.conftest import CAMERAS, POINTS, assert_problem, wait_job
from tests.app.server import Server


def _epochs(n: int, moved: int, seed: int = 1) -> tuple[dict, dict]:
    """Two inline epochs of ``n`` stations, ``moved`` of them by about 5 cm."""
    rng = np.random.default_rng(seed)
    xyz = np.array([4233187.0, 2308228.0, 4161469.0]) + rng.uniform(-5e3, 5e3, (n, 3))
    target = xyz + rng.normal(0, 0.002, xyz.shape)
    target[:moved] += rng.normal(0, 0.05, (moved, 3))

    def epoch(x: np.ndarray) -> dict:
        return {"stations": [{"id": f"S{k}", "xyz": x[k].tolist(), "sigma": [0.002] * 3,
                              "corr": [0, 0, 0]} for k in range(n)]}  # fmt: skip

    return epoch(xyz), epoch(target)


LONG = _epochs(1500, 300)
"""With detection "exclusion", which removes the 300 moved stations one fit at a time: 5.5 s here unbudgeted."""


def test_a_similarity_over_its_budget_is_a_422(app_client) -> None:
    source, target = LONG
    with app_client(sync_budget_s=0.3, load_samples=False) as c:
        started = time.perf_counter()
        r = c.post(
            "/v1/similarity",
            json={"source": source, "target": target, "detection": "exclusion"},
        )
        took = time.perf_counter() - started
    body = assert_problem(r, 422, "time budget of 0.3 s", "GEODESY_SYNC_BUDGET_S", "/v1/analyses")
    assert body["title"] == "Over the time budget" and body["error"] == "TimeBudgetError"
    assert took < 3.0, took  # parsing 2 x 1,500 stations and 0.3 s of fits


def test_an_analysis_over_its_budget_goes_on_as_a_job(app_client) -> None:
    """Any analysis checks its budget at its first iteration: with a budget of 1 us every
    one of them is queued, and the job gives what the immediate analysis gives."""
    with app_client(sync_budget_s=1e-6) as c:
        ids = {d["name"]: d["id"] for d in c.get("/v1/datasets").json()}
        source, target = ids["istanbul_1997-10.csv"], ids["istanbul_1998-03.csv"]
        r = c.post(
            "/v1/analyses", json={"source": {"dataset": source}, "target": {"dataset": target}}
        )
        assert r.status_code == 202, r.text
        job = wait_job(c, r.json()["id"])
        assert job["state"] == "succeeded", job
        queued = c.get(job["result_url"]).json()["result"]
        store = c.app.state.store
        now = compute(store.stations(source), store.stations(target), AnalysisOptions())
    assert queued == now.model_dump(mode="json")


def test_a_triangulation_over_its_budget_is_a_422(app_client) -> None:
    with app_client(sync_budget_s=1e-6, load_samples=False) as c:
        r = c.post("/v1/triangulations", json={**CAMERAS, "points": POINTS})
    assert_problem(r, 422, "time budget")


@pytest.mark.slow
def test_a_stopped_server_does_not_wait_for_long_work(tmp_path) -> None:
    """SIGTERM while a long similarity runs: the request ends at its 1 s budget with its
    422, and the server exits then (it waited for the whole computation)."""
    source, target = LONG
    server = Server(tmp_path / "var", sync_budget_s=1)
    answer: list[httpx.Response] = []
    client = threading.Thread(
        target=lambda: answer.append(
            httpx.post(
                server.url + "/v1/similarity",
                json={"source": source, "target": target, "detection": "exclusion"},
                timeout=60,
            )
        )
    )
    try:
        client.start()
        time.sleep(0.8)  # the body is sent and parsed, the fits are running
        stopped = time.monotonic()
        os.killpg(server.proc.pid, 15)
        server.proc.wait(timeout=30)
        exited = time.monotonic() - stopped
        client.join(30)
    finally:
        server.stop()
    assert answer and answer[0].status_code == 422, answer and answer[0].text[:300]
    assert "time budget" in answer[0].json()["detail"]
    assert exited < 4.0, exited
