"""Migrations, the job queue's leases, logs and metrics (issue 11, finding 9), on both databases."""

from __future__ import annotations

import datetime as dt
import json
import logging
import subprocess
import sys
import time
from pathlib import Path

import pytest
from alembic import command
from alembic.config import Config
from sqlalchemy import inspect, text
from sqlalchemy.exc import IntegrityError

from app.db import MIGRATIONS, Database, Job, now
from app.services.datasets import DatasetStore
from app.services.networks import NetworkService
from app.services.queue import JobQueue
from geodesy.io import read_stations
from geodesy.samples import SAMPLE_DATASETS
from tests.app.conftest import DATA
from tests.app.server import ROOT

HEAD = "0008"
"""The newest migration."""


def _url(tmp_path: Path, database_url: str | None) -> str:
    return database_url or f"sqlite:///{tmp_path / 'geodesy.db'}"


def _upgrade_to(db: Database, revision: str) -> None:
    """Migrate ``db`` to ``revision`` only (an older schema, as an earlier release left it)."""
    with db.engine.connect() as conn:
        cfg = Config()
        cfg.set_main_option("script_location", str(MIGRATIONS))
        cfg.attributes["connection"] = conn
        command.upgrade(cfg, revision)
        conn.commit()


def test_a_database_of_the_first_migration_upgrades_with_its_data(
    tmp_path: Path, database_url
) -> None:
    db = Database(_url(tmp_path, database_url))
    _upgrade_to(db, "0001")
    assert db.revision() == "0001"
    with db.engine.begin() as conn:  # a job and a dataset as the first schema stored them
        conn.execute(
            text(
                "INSERT INTO jobs (id, kind, state, progress, created, updated) "
                "VALUES ('a', 'batch', 'succeeded', 1.0, :t, :t)"
            ),
            {"t": now()},
        )
        conn.execute(
            text(
                "INSERT INTO datasets (id, name, format, files, original_names, summary, created)"
                " VALUES ('d', 'n', 'csv', '[\"file0.csv\"]', '[\"x.csv\"]', "
                '\'{"ids": ["A"]}\', :t)'
            ),
            {"t": now()},
        )
    db.upgrade()
    assert db.revision() == HEAD
    columns = {c["name"] for c in inspect(db.engine).get_columns("jobs")}
    assert {"payload", "attempts", "worker", "lease_expires"} <= columns
    with db.session() as s:
        job = s.get(Job, "a")
    assert job is not None and job.state == "succeeded" and job.attempts == 0
    with db.engine.connect() as conn:
        assert conn.execute(text("SELECT name FROM datasets")).scalar() == "n"
    db.engine.dispose()


def test_the_summaries_of_a_0003_database_get_their_latest_state(
    tmp_path: Path, database_url
) -> None:
    """0004 fills each summary's latest state from the row of its latest epoch."""
    db = Database(_url(tmp_path, database_url))
    _upgrade_to(db, "0003")
    with db.engine.begin() as conn:
        _network(conn, "n")
        for station, key, state in (("A", 1, "ok"), ("A", 2, "alarm"), ("B", 1, "warning")):
            conn.execute(
                text(
                    "INSERT INTO station_epochs (network_id, station, epoch_key, epoch, state, "
                    "d1_mm, d2_mm, d3_mm, s1_mm, s2_mm, s3_mm, p_value) "
                    "VALUES ('n', :s, :k, 2025.0, :state, 0, 0, 0, 1, 1, 1, 0.5)"
                ),
                {"s": station, "k": key, "state": state},
            )
        for station, key in (("A", 2), ("B", 1), ("C", 7)):  # C: no row (counts as ok)
            conn.execute(
                text(
                    "INSERT INTO station_summaries (network_id, station, latest_key, count, "
                    "t_min, t_max, sums) VALUES ('n', :s, :k, 1, 0, 0, '[]')"
                ),
                {"s": station, "k": key},
            )
    db.upgrade()
    assert db.revision() == HEAD
    with db.engine.connect() as conn:
        rows = conn.execute(
            text("SELECT station, latest_state FROM station_summaries ORDER BY station")
        ).all()
    assert [tuple(r) for r in rows] == [("A", "alarm"), ("B", "warning"), ("C", "ok")]
    db.engine.dispose()


def test_a_0004_network_keeps_deciding_each_epoch_alone(tmp_path: Path, database_url) -> None:
    """0005 adds the reference model and persistence; a network made before has neither:
    model epoch, 1 of 1 (its states were decided so), its summaries without a window."""
    db = Database(_url(tmp_path, database_url))
    _upgrade_to(db, "0004")
    with db.engine.begin() as conn:
        thresholds = '{"horizontal_mm": {"warning": 1, "alarm": 2}, "vertical_mm": {"warning": 1, "alarm": 2}}'
        _network(conn, "n", name="old", thresholds=thresholds)
    db.upgrade()
    assert db.revision() == HEAD
    networks = NetworkService(db, DatasetStore(db, tmp_path / "var"), 100, notify=print)
    net = networks.get("n")
    assert net.reference.model == "epoch" and net.reference.training_start is None
    assert (net.persistence.epochs, net.persistence.of) == (1, 1)
    assert networks.status("n").stations == []
    db.engine.dispose()


def test_a_0005_network_with_a_webhook_gets_its_secret(tmp_path: Path, database_url) -> None:
    """0006 adds the webhook secrets: each network with a webhook URL gets its own."""
    db = Database(_url(tmp_path, database_url))
    _upgrade_to(db, "0005")
    with db.engine.begin() as conn:
        for network_id, url in (
            ("a", "https://example.org/hook"),
            ("b", None),
            ("c", "https://e.org/"),
        ):
            _network(conn, network_id, webhook_url=url)
    db.upgrade()
    assert db.revision() == HEAD
    with db.engine.connect() as conn:
        rows = dict(conn.execute(text("SELECT id, webhook_secret FROM networks")).all())
    assert rows["b"] is None and rows["a"] != rows["c"]
    assert all(len(rows[k]) == 64 and int(rows[k], 16) >= 0 for k in "ac")
    db.engine.dispose()


def test_a_pre_migration_database_is_adopted(tmp_path: Path) -> None:
    """Made by the old ``create_all``: stamped at 0001, then upgraded, nothing lost."""
    db = Database(f"sqlite:///{tmp_path / 'old.db'}")
    with db.engine.begin() as conn:
        conn.execute(
            text(
                "CREATE TABLE datasets (id VARCHAR(32) PRIMARY KEY, name VARCHAR(200), "
                "format VARCHAR(16), files JSON, original_names JSON, summary JSON, "
                "created DATETIME)"
            )
        )
        conn.execute(
            text(
                "CREATE TABLE analyses (id VARCHAR(32) PRIMARY KEY, kind VARCHAR(16), "
                "request JSON, result TEXT, created DATETIME)"
            )
        )
        conn.execute(
            text(
                "CREATE TABLE jobs (id VARCHAR(32) PRIMARY KEY, kind VARCHAR(16), "
                "state VARCHAR(16), progress FLOAT, error JSON, result_id VARCHAR(32), "
                "created DATETIME, updated DATETIME)"
            )
        )
        conn.execute(text("INSERT INTO analyses (id, kind, request) VALUES ('r', 'batch', '{}')"))
    db.upgrade()
    assert db.revision() == HEAD
    with db.engine.connect() as conn:
        assert conn.execute(text("SELECT id FROM analyses")).scalar() == "r"
    db.engine.dispose()


def test_migrating_from_the_command_line(tmp_path: Path) -> None:
    env = {"GEODESY_DATA_DIR": str(tmp_path / "var"), "PATH": "/usr/bin:/bin"}
    proc = subprocess.run(
        [sys.executable, "-m", "app", "upgrade"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert f"database at revision {HEAD}" in proc.stdout


def test_leases_are_exclusive_and_expire(tmp_path: Path, database_url) -> None:
    db = Database(_url(tmp_path, database_url))
    db.upgrade()
    queue = JobQueue(db, lease_s=60.0, max_attempts=2)
    job_id = queue.enqueue("batch", {"x": 1})
    assert queue.claim("w0", ("webhook",)) is None  # a worker takes only its own kinds
    first = queue.claim("w1", ("batch",))
    assert first is not None and first.id == job_id and first.attempts == 1
    assert queue.claim("w2", ("batch",)) is None  # held by a live lease
    with db.session.begin() as s:  # w1 dies: its lease runs out
        s.get(Job, job_id).lease_expires = now() - dt.timedelta(seconds=1)
    second = queue.claim("w2", ("batch",))
    assert second is not None and second.attempts == 2 and second.payload == {"x": 1}
    queue.succeed(job_id, "w1", "late")  # the dead worker's late word is ignored
    with db.session() as s:
        assert s.get(Job, job_id).state == "running"
    with db.session.begin() as s:
        s.get(Job, job_id).lease_expires = now() - dt.timedelta(seconds=1)
    assert queue.claim("w3", ("batch",)) is None  # max_attempts reached: failed, not claimed
    with db.session() as s:
        job = s.get(Job, job_id)
    assert job.state == "failed" and "stopped 2 times" in job.error["detail"]
    db.engine.dispose()


def test_one_log_line_per_request_and_json_logs(app_client, geodesy_log) -> None:
    with app_client(log_format="json") as c:
        r = c.get("/v1/datasets", headers={"X-Request-ID": "abc-123"})
        assert r.headers["x-request-id"] == "abc-123"
        records = [rec for rec in geodesy_log if getattr(rec, "request_id", None) == "abc-123"]
        assert len(records) == 1
        rec = records[0]
        assert (rec.method, rec.route, rec.status) == ("GET", "/v1/datasets", 200)
        assert rec.duration_ms >= 0
        handler = next(h for h in logging.getLogger("geodesy").handlers if hasattr(h, "_geodesy"))
        line = json.loads(handler.format(rec))
        assert line["request_id"] == "abc-123" and line["route"] == "/v1/datasets"
        odd = c.get("/v1/datasets", headers={"X-Request-ID": "bad id\twith tab"})
        assert len(odd.headers["x-request-id"]) == 32  # a new id, not the client's


def test_metrics(app_client) -> None:
    with app_client(api_keys="k") as c:
        assert c.get("/metrics").status_code == 401  # behind the key like /v1
        key = {"X-API-Key": "k"}
        c.get("/v1/datasets", headers=key)
        path = DATA / "istanbul_1997-10.csv"
        c.post("/v1/datasets", files=[("files", (path.name, path.read_bytes()))], headers=key)
        r = c.get("/metrics", headers=key)
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/plain")
    body = r.text
    assert 'geodesy_requests_total{method="GET",route="/v1/datasets",status="200"} 1.0' in body
    assert 'geodesy_request_duration_seconds_bucket{le="0.005",method="GET"' in body
    assert 'geodesy_jobs{state="queued"} 0.0' in body
    assert f"geodesy_datasets_ingested_total {len(SAMPLE_DATASETS) + 1}.0" in body  # + 1 upload
    with app_client(metrics=False) as c:
        assert c.get("/metrics").status_code == 404


def test_stale_staging_folders_go_live_ones_stay(app_client) -> None:
    import os
    import time

    from app.services.datasets import _HOST

    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()  # its pid belongs to no process now
    with app_client() as c:
        store = c.app.state.store
        mine = store.tmp_root / f"tmp-{_HOST}-{os.getpid()}-{'a' * 32}"
        dead = store.tmp_root / f"tmp-{_HOST}-{gone.pid}-{'b' * 32}"
        other_host = store.tmp_root / f"tmp-elsewhere-1-{'c' * 32}"
        old = store.tmp_root / f"tmp-elsewhere-2-{'d' * 32}"
        for folder in (mine, dead, other_host, old):
            folder.mkdir()
        past = time.time() - 2 * store.stale_s
        os.utime(old, (past, past))
        store.cleanup()
        assert mine.exists() and other_host.exists()  # live owner, or maybe live elsewhere
        assert not dead.exists() and not old.exists()


def test_an_ingest_that_died_leaves_no_dataset_after_a_restart(app_client) -> None:
    """A process killed between storing an epoch's dataset and its network epoch left the
    dataset for ever (11 after 19 kills): a restart removes it once it is stale; the epochs
    the network holds, its reference and a user's own upload stay."""
    with app_client(load_samples=False, stale_upload_s=0.001) as client:
        store, networks = client.app.state.store, client.app.state.networks
        levels = {
            "horizontal_mm": {"warning": 10, "alarm": 20},
            "vertical_mm": {"warning": 30, "alarm": 60},
        }
        r = client.post("/v1/networks", json={"name": "n", "thresholds": levels})
        net = r.json()["id"]
        epochs = [read_stations(DATA / f"istanbul_{m}.csv") for m in ("1997-10", "1998-03")]
        for k, e in enumerate(epochs):
            networks.ingest(
                net, lambda e=e, k=k: store.add_stations(e, name=f"e{k}", network_id=net).id, None
            )
        orphan = store.add_stations(epochs[1], name="died", network_id=net).id  # no epoch holds it
        own = client.post(
            "/v1/datasets",
            files=[("files", ("x.csv", (DATA / "istanbul_1998-03.csv").read_bytes()))],
        )
        kept = {d["id"] for d in client.get("/v1/datasets").json()} - {orphan}
        time.sleep(0.05)  # older than stale_upload_s
        assert store.orphans() == [orphan]
        store.cleanup()  # what a process does at start
        assert {d["id"] for d in client.get("/v1/datasets").json()} == kept
        assert own.json()["id"] in kept and client.get(f"/v1/networks/{net}").json()["epochs"] == 2


def _network(
    conn, network_id: str, *, name: str | None = None, thresholds: str = "{}", **more: str | None
) -> None:
    """A network row with the columns of every revision (``more``: columns of later ones)."""
    values = {"id": network_id, "name": name or network_id, "options": "{}"}
    values |= {"thresholds": thresholds, "created": now(), **more}
    conn.execute(
        text(f"INSERT INTO networks ({', '.join(values)}) VALUES (:{', :'.join(values)})"), values
    )


OLD_COLUMNS = "d1_mm, d2_mm, d3_mm, s1_mm, s2_mm, s3_mm"
"""The station rows' figures before 0008."""
COLUMNS = ", ".join(
    [*(f"displacement_{k}_mm" for k in (1, 2, 3)), *(f"sigma_{k}_mm" for k in (1, 2, 3))]
)


def _station_row(conn, network_id: str, station: str, columns: str = COLUMNS) -> None:
    conn.execute(
        text(
            "INSERT INTO station_epochs (network_id, station, epoch_key, epoch, state, "
            f"{columns}, p_value) VALUES (:n, :s, 1, 2025.0, 'ok', 1, 2, 3, 4, 5, 6, 0.5)"
        ),
        {"n": network_id, "s": station},
    )


def test_0007_and_0008_give_every_network_row_its_network_and_names(
    tmp_path: Path, database_url
) -> None:
    """0007 adds the foreign keys: a 0006 database's rows of no network are removed (they
    were unreachable), the others kept; then a network's rows go with it, a row of no
    network is refused, and a dataset of a removed network stays, without it. 0008 renames
    the station rows' figures, their values kept."""
    db = Database(_url(tmp_path, database_url))
    _upgrade_to(db, "0006")
    with db.engine.begin() as conn:
        _network(conn, "n")
        _station_row(conn, "n", "A", OLD_COLUMNS)
        _station_row(conn, "gone", "B", OLD_COLUMNS)  # a network that no longer exists
        conn.execute(
            text(
                "INSERT INTO datasets (id, name, format, files, original_names, summary, "
                "created, network_id) VALUES (:d, 'e', 'csv', '[]', '[]', '{}', :t, :n)"
            ),
            [{"d": "d1", "t": now(), "n": "n"}, {"d": "d2", "t": now(), "n": "gone"}],
        )
    db.upgrade()
    assert db.revision() == HEAD
    with db.engine.connect() as conn:
        rows = conn.execute(text(f"SELECT network_id, station, {COLUMNS} FROM station_epochs"))
        owners = dict(conn.execute(text("SELECT id, network_id FROM datasets")).all())
    assert [tuple(r) for r in rows] == [("n", "A", 1, 2, 3, 4, 5, 6)]  # 0008: the names
    assert owners == {"d1": "n", "d2": None}
    found = inspect(db.engine)
    for table in ("network_epochs", "station_epochs", "station_summaries", "alerts"):
        (fk,) = found.get_foreign_keys(table)
        assert fk["referred_table"] == "networks" and fk["options"]["ondelete"] == "CASCADE"
    with db.engine.begin() as conn, pytest.raises(IntegrityError):
        _station_row(conn, "nobody", "C")
    with db.engine.begin() as conn:
        conn.execute(text("DELETE FROM networks WHERE id = 'n'"))
    with db.engine.connect() as conn:
        assert conn.execute(text("SELECT count(*) FROM station_epochs")).scalar() == 0
        assert dict(conn.execute(text("SELECT id, network_id FROM datasets")).all()) == {
            "d1": None,
            "d2": None,
        }
    db.engine.dispose()
