"""Real servers with several worker processes on SQLite and PostgreSQL: a worker killed with
SIGKILL during a batch and uploads, concurrent clients, slow clients (issue 11, findings 1,
2 and 7). Bounded in time and in requests; loopback only."""

from __future__ import annotations

import os
import signal
import socket
import threading
import time
from pathlib import Path

import httpx
import pytest
from sqlalchemy import select

from app.db import Database, Job
from tests.app.conftest import DATA
from tests.app.server import Server

E1, E2 = DATA / "istanbul_1997-10.csv", DATA / "istanbul_1998-03.csv"
pytestmark = pytest.mark.slow


def _settings(database_url: str | None, **extra: object) -> dict[str, object]:
    out: dict[str, object] = {"load_samples": 1, **extra}
    if database_url:
        out["database_url"] = database_url
    return out


def _db(server_dir: Path, database_url: str | None) -> Database:
    return Database(database_url or f"sqlite:///{(server_dir / 'geodesy.db').resolve()}")


def _listed(url: str) -> list[dict]:
    return httpx.get(url + "/v1/datasets", params={"limit": 10_000}, timeout=30).json()


def _datasets(url: str) -> dict[str, str]:
    """The ids of the samples by name."""
    return {d["name"]: d["id"] for d in _listed(url)}


class Uploader(threading.Thread):
    """Uploads a file again and again until stopped; records what came back."""

    def __init__(self, url: str) -> None:
        super().__init__(daemon=True)
        self.url, self.stop = url, threading.Event()
        self.created: list[str] = []
        self.statuses: list[int] = []
        self.dropped = 0  # connections the killed worker took with it

    def run(self) -> None:
        with httpx.Client(timeout=30) as client:
            while not self.stop.is_set():
                try:
                    r = client.post(
                        self.url + "/v1/datasets",
                        files=[("files", (E2.name, E2.read_bytes()))],
                    )
                except httpx.TransportError:
                    self.dropped += 1
                    continue
                self.statuses.append(r.status_code)
                if r.status_code == 201:
                    self.created.append(r.json()["id"])


def test_a_killed_worker_loses_nothing_of_the_others(tmp_path: Path, database_url) -> None:
    data_dir = tmp_path / "var"
    server = Server(
        data_dir,
        **_settings(
            database_url,
            workers=2,
            max_concurrent_jobs=1,  # one job per process: the two batches land on both
            job_lease_s=2,
            job_poll_s=0.1,
        ),
    )
    db = _db(data_dir, database_url)
    uploaders = [Uploader(server.url) for _ in range(3)]
    try:
        ids = _datasets(server.url)
        body = {
            "reference": {"dataset": ids["istanbul_1997-10.csv"]},
            "epochs": [{"dataset": ids["istanbul_1998-03.csv"]}] * 800,
        }
        jobs = [httpx.post(server.url + "/v1/batches", json=body, timeout=30) for _ in range(2)]
        assert [r.status_code for r in jobs] == [202, 202], [r.text for r in jobs]
        job_ids = [r.json()["id"] for r in jobs]
        for u in uploaders:
            u.start()
        deadline = time.monotonic() + 30
        while True:  # until both jobs run, on different processes
            with db.session() as s:
                rows = s.scalars(select(Job).where(Job.id.in_(job_ids))).all()
            workers = {r.id: r.worker for r in rows if r.state == "running"}
            if len(set(workers.values())) == 2:
                break
            assert time.monotonic() < deadline, [(r.state, r.worker) for r in rows]
            time.sleep(0.05)
        victim, survivor = job_ids
        os.kill(int(workers[victim].split(":")[1]), signal.SIGKILL)
        deadline = time.monotonic() + 120
        while True:
            states = {j: httpx.get(f"{server.url}/v1/jobs/{j}", timeout=30).json() for j in job_ids}
            if all(s["state"] in ("succeeded", "failed") for s in states.values()):
                break
            assert time.monotonic() < deadline, states
            time.sleep(0.2)
        time.sleep(1.0)  # uploads during and after the restart of the killed worker
        for u in uploaders:
            u.stop.set()
        for u in uploaders:
            u.join(60)
        listed = {d["id"] for d in _listed(server.url)}
    finally:
        for u in uploaders:
            u.stop.set()
        server.stop()
        db.engine.dispose()
    assert states[survivor]["state"] == "succeeded" and states[survivor]["error"] is None
    assert states[survivor]["attempts"] == 1
    # the killed worker's job ran again elsewhere, from its stored payload
    assert states[victim]["state"] == "succeeded" and states[victim]["attempts"] == 2
    statuses = [s for u in uploaders for s in u.statuses]
    assert statuses and set(statuses) == {201}, sorted(set(statuses))  # no 5xx
    created = [i for u in uploaders for i in u.created]
    assert set(created) <= listed  # every acknowledged upload is there


def test_sixteen_clients_get_no_server_error(tmp_path: Path, database_url) -> None:
    server = Server(tmp_path / "var", **_settings(database_url, workers=2))
    statuses: list[int] = []
    errors: list[str] = []
    try:
        ids = _datasets(server.url)
        analysis = {
            "source": {"dataset": ids["istanbul_1997-10.csv"]},
            "target": {"dataset": ids["sinex/istanbul_1998-03.snx"]},
        }
        stop = time.monotonic() + 6.0

        def client(k: int) -> None:
            with httpx.Client(base_url=server.url, timeout=60) as c:
                while time.monotonic() < stop:
                    try:
                        if k % 2:
                            r = c.post(
                                "/v1/datasets", files=[("files", (E1.name, E1.read_bytes()))]
                            )
                        else:
                            r = c.post("/v1/analyses", json=analysis)
                        statuses.append(r.status_code)
                    except httpx.HTTPError as err:
                        errors.append(repr(err))

        threads = [threading.Thread(target=client, args=(k,)) for k in range(16)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(120)
    finally:
        server.stop()
    assert not errors, errors[:3]
    assert len(statuses) > 50 and set(statuses) == {201}, sorted(set(statuses))


def test_slow_clients_are_answered_408_and_let_go(tmp_path: Path) -> None:
    server = Server(tmp_path / "var", body_timeout_s=1)
    sockets = []
    try:
        for _ in range(50):  # half-sent bodies: headers promise 1000 bytes, 10 arrive
            s = socket.create_connection(("127.0.0.1", server.port), timeout=10)
            s.sendall(
                b"POST /v1/similarity HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                b"Content-Length: 1000\r\n\r\n" + b'{"source":'
            )
            sockets.append(s)
        started = time.monotonic()
        assert httpx.get(server.url + "/healthz", timeout=5).status_code == 200
        assert time.monotonic() - started < 1.0  # the stalled bodies block nobody
        answers = []
        for s in sockets:
            data = b""
            while chunk := s.recv(65536):  # until the server closes the connection
                data += chunk
            answers.append(data)
        elapsed = time.monotonic() - started
    finally:
        for s in sockets:
            s.close()
        server.stop()
    assert all(a.startswith(b"HTTP/1.1 408") for a in answers), answers[0][:200]
    assert all(b"application/problem+json" in a for a in answers)
    assert elapsed < 10.0  # each connection was let go about 1 s after it stalled
