"""A real uvicorn server on a free loopback port: upload, analyse, restart, find everything."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from app.db import Database, Job
from tests.app.conftest import DATA

ROOT = Path(__file__).resolve().parents[2]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    def __init__(self, data_dir: Path) -> None:
        self.port = _free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        env = {**os.environ, "GEODESY_DATA_DIR": str(data_dir)}
        self.proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "uvicorn",
                "--factory",
                "app.main:create_app",
                "--host",
                "127.0.0.1",
                "--port",
                str(self.port),
            ],
            cwd=ROOT,
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            try:
                if httpx.get(self.url + "/readyz", timeout=1).status_code == 200:
                    return
            except httpx.HTTPError:
                time.sleep(0.1)
        self.stop()
        raise RuntimeError(f"server did not start: {self.proc.stderr.read().decode()[-2000:]}")

    def stop(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            self.proc.kill()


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
