"""A service on a temporary data directory, with the sample datasets loaded."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.config import Settings
from app.main import create_app

DATA = Path(__file__).resolve().parents[2] / "data"


def make_client(tmp_path: Path, **settings) -> TestClient:
    """A service on ``tmp_path/var`` (SQLite there unless ``database_url`` is given)."""
    return TestClient(
        create_app(Settings(**{"data_dir": tmp_path / "var", "load_samples": True, **settings})),
        base_url="http://127.0.0.1",  # a Host the service answers to by default
    )


@pytest.fixture
def app_client(tmp_path: Path, database_url: str | None):
    """``app_client(**settings)``: services on both databases (the ``database_url`` params);
    their data directories are removed after the test."""
    made = []

    def build(**settings) -> TestClient:
        c = make_client(tmp_path / str(len(made)), database_url=database_url, **settings)
        made.append(c)
        return c

    yield build
    for c in made:
        c.app.state.db.engine.dispose()
        shutil.rmtree(c.app.state.settings.data_dir, ignore_errors=True)


@pytest.fixture
def client(app_client):
    """A service with the samples, on SQLite and on PostgreSQL."""
    with app_client() as c:
        yield c


@pytest.fixture(scope="module")
def epochs() -> list[dict]:
    """The simulated slope (tests/app/slope.py) as JSON epochs."""
    from tests.app.slope import slope_epochs

    return slope_epochs()


@pytest.fixture
def datasets(client) -> dict[str, str]:
    """Sample dataset ids by name."""
    return {d["name"]: d["id"] for d in client.get("/v1/datasets").json()}


def assert_problem(response, status: int, *fragments: str) -> dict:
    assert response.status_code == status, response.text
    assert response.headers["content-type"].startswith("application/problem+json")
    body = response.json()
    assert {"type", "title", "status", "detail", "instance"} <= body.keys()
    assert body["status"] == status
    for f in fragments:
        assert f in body["detail"], body
    return body


def epoch_json(path: Path) -> dict:
    from geodesy.io import read_stations

    s = read_stations(path)
    return {
        "stations": [
            {"id": i, "xyz": s.xyz[k].tolist(), "cov": s.cov[k].tolist()}
            for k, i in enumerate(s.ids)
        ]
    }


@pytest.fixture
def geodesy_log():
    """The records of the ``geodesy`` loggers during the test (which do not propagate)."""
    import logging

    records: list[logging.LogRecord] = []

    class Collect(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            records.append(record)

    handler = Collect(logging.DEBUG)
    logger = logging.getLogger("geodesy")
    logger.addHandler(handler)
    yield records
    logger.removeHandler(handler)


def wait_job(client, job_id: str, timeout_s: float = 120.0) -> dict:
    """Poll ``/v1/jobs/{job_id}`` until it succeeded or failed; the job document."""
    import time

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        job = client.get(f"/v1/jobs/{job_id}").json()
        if job["state"] in ("succeeded", "failed"):
            return job
        time.sleep(0.05)
    raise AssertionError(f"job {job_id} did not finish")


E1, E2 = DATA / "istanbul_1997-10.csv", DATA / "istanbul_1998-03.csv"
"""The Istanbul epochs (the seed's sample pair)."""
CAMERAS = {
    "camera1": {
        "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
        "centre": [0, 0, 0],
        "focal_px": 600,
    },
    "camera2": {
        "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
        "centre": [1, 0, 0],
        "focal_px": 600,
    },
}
"""Two cameras 1 m apart, both looking along z (a POST /v1/triangulations body's part)."""
POINTS = [{"id": "a", "p1": [0, 0], "p2": [-60, 0]}, {"id": "b", "p1": [10, 0], "p2": [-50, 0]}]
"""Two correspondences of those cameras (pixels)."""


def upload_series(client) -> str:
    """The id of an uploaded time series dataset (NGL's COVE.tenv3)."""
    path = DATA / "ngl" / "COVE.tenv3"
    r = client.post("/v1/datasets", files=[("files", (path.name, path.read_bytes()))])
    assert r.status_code == 201, r.text
    return r.json()["id"]


def post_similarity(client, mutate):
    """POST /v1/similarity of the Istanbul pair after ``mutate(body)``."""
    body = {"source": epoch_json(E1), "target": epoch_json(E2)}
    mutate(body)
    return client.post("/v1/similarity", json=body)
