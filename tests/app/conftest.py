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
    return TestClient(
        create_app(Settings(data_dir=tmp_path / "var", load_samples=True, **settings))
    )


@pytest.fixture
def client(tmp_path: Path):
    """A service on a data directory of its own, removed after the test."""
    with make_client(tmp_path) as c:
        yield c
    shutil.rmtree(tmp_path / "var", ignore_errors=True)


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
