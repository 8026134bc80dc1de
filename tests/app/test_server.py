"""A real uvicorn server on a free loopback port: upload, analyse, restart, find everything."""

from __future__ import annotations

from pathlib import Path

import httpx
import pytest

from app.db import Database, Job
from tests.app.conftest import DATA
from tests.app.server import Server


@pytest.mark.slow
def test_upload_analyse_restart(tmp_path: Path) -> None:
    data_dir = tmp_path / "var"
    server = Server(data_dir)
    try:
        ids = []
        for name in ("sinex/istanbul_1997-10.snx", "istanbul_1998-03.csv"):
            p = DATA / name
            r = httpx.post(
                server.url + "/v1/datasets", files=[("files", (p.name, p.read_bytes()))], timeout=30
            )
            assert r.status_code == 201, r.text
            ids.append(r.json()["id"])
        r = httpx.post(
            server.url + "/v1/analyses",
            json={"source": {"dataset": ids[0]}, "target": {"dataset": ids[1]}},
            timeout=30,
        )
        assert r.status_code == 201, r.text
        analysis = r.json()
        geojson = httpx.get(
            server.url + f"/v1/analyses/{analysis['id']}/displacements.geojson", timeout=30
        ).json()
    finally:
        server.stop()
    # a job that was running when the server died
    db = Database(f"sqlite:///{(data_dir / 'geodesy.db').resolve()}")
    with db.session.begin() as s:
        s.add(Job(id="f" * 32, kind="batch", state="running", progress=0.5))
    db.engine.dispose()
    server = Server(data_dir)
    try:
        listed = {d["id"] for d in httpx.get(server.url + "/v1/datasets", timeout=30).json()}
        assert set(ids) <= listed
        assert (
            httpx.get(server.url + f"/v1/analyses/{analysis['id']}", timeout=30).json() == analysis
        )
        assert (
            httpx.get(
                server.url + f"/v1/analyses/{analysis['id']}/displacements.geojson", timeout=30
            ).json()
            == geojson
        )
        job = httpx.get(server.url + "/v1/jobs/" + "f" * 32, timeout=30).json()
        assert job["state"] == "failed" and "stopped" in job["error"]["detail"]
    finally:
        server.stop()
