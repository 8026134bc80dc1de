"""The operator's findings of issue 11, reproduced (each now a 4xx, or no leak), on both
databases. Multi-process and slow-client findings are in test_workers.py."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.db import Dataset
from geodesy.samples import SAMPLE_DATASETS
from tests.app.conftest import DATA, assert_problem, epoch_json

E1, E2 = DATA / "istanbul_1997-10.csv", DATA / "istanbul_1998-03.csv"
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
POINTS = [{"id": "a", "p1": [0, 0], "p2": [-60, 0]}, {"id": "b", "p1": [10, 0], "p2": [-50, 0]}]


def _series(client) -> str:
    path = DATA / "ngl" / "COVE.tenv3"
    r = client.post("/v1/datasets", files=[("files", (path.name, path.read_bytes()))])
    assert r.status_code == 201, r.text
    return r.json()["id"]


def _similarity(client, mutate) -> dict:
    body = {"source": epoch_json(E1), "target": epoch_json(E2)}
    mutate(body)
    return client.post("/v1/similarity", json=body)


# --- 4: 5xx from unhandled errors ---------------------------------------------------------


def test_bad_epochs_are_422_naming_the_field(client) -> None:
    ts = _series(client)
    body = {"source": {"dataset": ts, "epoch": "xx"}, "target": {"dataset": ts, "epoch": "2019.5"}}
    assert_problem(client.post("/v1/analyses", json=body), 422, "body.source.epoch", "'xx'")
    for bad, words in (("", "at least 1"), ("garbage", "'garbage'"), ("nan", "1900 and 2200")):
        r = client.get(f"/v1/datasets/{ts}/stations", params={"epoch": bad})
        assert_problem(r, 422, words)
    r = client.get(f"/v1/datasets/{ts}/stations", params={"epoch": "1e308"})
    assert_problem(r, 422, "between 1900 and 2200")


def test_a_batch_epoch_that_fails_is_an_error_row(client, datasets) -> None:
    ts = _series(client)
    reference = {"dataset": datasets["istanbul_1997-10.csv"]}
    body = {"reference": reference, "epochs": [{"dataset": ts, "epoch": "xx"}]}
    assert_problem(client.post("/v1/batches", json=body), 422, "body.epochs.0.epoch")
    good, missing = datasets["istanbul_1998-03.csv"], {"dataset": ts, "epoch": "1990.0"}
    body = {"reference": reference, "epochs": [{"dataset": good}, missing]}
    r = client.post("/v1/batches", json=body)
    assert r.status_code == 202, r.text
    from tests.app.conftest import wait_job

    job = wait_job(client, r.json()["id"])
    assert job["state"] == "succeeded", job
    rows = client.get(job["result_url"]).json()["rows"]
    assert rows[0]["error"] is None and "no record within half a day" in rows[1]["error"]


def test_overflowing_covariance_and_coordinates_are_422(client) -> None:
    def huge_cov(body):
        body["source"]["stations"][0]["cov"][0][0] = 1e308

    assert_problem(_similarity(client, huge_cov), 422, "station 0 ('IST1')")

    def huge_xyz(body):
        body["source"]["stations"][0]["xyz"] = [1e308, 1e308, 1e308]

    body = assert_problem(_similarity(client, huge_xyz), 422, "station 'IST1'", "at most 1e+12")
    assert "collinear" not in body["detail"]


@pytest.mark.parametrize(
    ("plane", "words"),
    [
        ({"normal": [0, 0, 0], "distance": 10}, "normal must be 3 finite numbers"),
        ({"normal": [0, 0, 1], "distance": 1e308}, "distance must be finite"),
        ({"normal": [0, 0, 1], "distance": 0}, "passes through the centre of camera 1"),
    ],
)
def test_degenerate_planes_are_422(client, plane: dict, words: str) -> None:
    body = {**CAMERAS, "points": POINTS, "plane": plane}
    assert_problem(client.post("/v1/triangulations", json=body), 422, words)


def test_a_nul_in_a_file_name_is_422_and_stores_nothing(client) -> None:
    content = E1.read_bytes()
    body = (
        b'--b\r\nContent-Disposition: form-data; name="files"; filename="a\x00b.csv"\r\n'
        b"Content-Type: text/csv\r\n\r\n" + content + b"\r\n--b--\r\n"
    )
    r = client.post(
        "/v1/datasets", content=body, headers={"content-type": "multipart/form-data; boundary=b"}
    )
    assert_problem(r, 422, "printable")
    with client.app.state.db.session() as s:
        assert s.query(Dataset).count() == len(SAMPLE_DATASETS)  # the samples only


# --- 5: leaks -----------------------------------------------------------------------------


def test_an_internal_error_names_only_a_request_id(app_client, monkeypatch, geodesy_log) -> None:
    import app.services.similarity as service

    def broken(*_args, **_kwargs):
        raise RuntimeError("SELECT * FROM secrets WHERE path = '/srv/geodesy/var/x.db'")

    monkeypatch.setattr(service, "compute", broken)
    with app_client() as c:
        raw = TestClient(c.app, raise_server_exceptions=False, base_url="http://127.0.0.1")
        r = _similarity(raw, lambda body: None)
    body = assert_problem(r, 500, "internal error")
    assert "SELECT" not in r.text and "/srv" not in r.text and "RuntimeError" not in r.text
    assert r.headers["x-request-id"] == body["request_id"]
    assert r.headers["connection"] == "close"  # the server drops it after a 500
    logged = [rec for rec in geodesy_log if body["request_id"] in rec.getMessage()]
    assert logged and "SELECT * FROM secrets" in (logged[0].exc_text or str(logged[0].exc_info))


def test_messages_name_uploaded_files_not_stored_paths(client, datasets) -> None:
    body = {
        "source": {"dataset": datasets["istanbul_1997-10.csv"]},
        "target": {"dataset": datasets["sinex/auspos_str1_excerpt.snx"]},
    }
    problem = assert_problem(client.post("/v1/analyses", json=body), 422, "common")
    root = str(client.app.state.store.root)
    assert root not in problem["detail"] and "/datasets/" not in problem["detail"]
    assert "'istanbul_1997-10.csv'" in problem["detail"]
    ts = _series(client)
    r = client.get(f"/v1/datasets/{ts}/stations", params={"epoch": "1990.0"})
    problem = assert_problem(r, 422, "COVE.tenv3")
    assert "file0" not in problem["detail"] and root not in problem["detail"]


def test_readiness_names_no_database_host(app_client, tmp_path: Path) -> None:
    with app_client() as c:
        c.app.state.db.engine.dispose()
        c.app.state.db.ping = lambda: (_ for _ in ()).throw(OSError("10.1.2.3:5432 refused"))
        r = c.get("/readyz")
    problem = assert_problem(r, 503, "not reachable")
    assert "10.1.2.3" not in r.text and "5432" not in r.text and problem["status"] == 503


# --- 6: lax input ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("field", "value"), [("alpha", "0.05"), ("tol", True), ("max_iter", "3"), ("max_iter", 2.5)]
)
def test_numbers_are_strict(client, field: str, value) -> None:
    r = _similarity(client, lambda body: body.update({field: value}))
    assert_problem(r, 422, f"body.{field}")


def test_strings_are_bounded_and_ids_unique(client) -> None:
    def long_frame(body):
        body["source"]["frame"] = "x" * 100_000

    r = _similarity(client, long_frame)
    assert_problem(r, 422, "body.source.frame")
    assert len(r.content) < 10_000  # the megabyte is not echoed back
    dup = copy.deepcopy(POINTS)
    dup[1]["id"] = "a"
    r = client.post("/v1/triangulations", json={**CAMERAS, "points": dup})
    assert_problem(r, 422, "duplicate point id 'a'")


# --- 3: limits ------------------------------------------------------------------------------


def test_station_limit_applies_to_uploads_and_batches(app_client) -> None:
    with app_client(max_stations=4, load_samples=False) as c:
        r = c.post("/v1/datasets", files=[("files", (E1.name, E1.read_bytes()))])
        assert_problem(r, 422, "5 stations, the limit is 4")
        with c.app.state.db.session() as s:
            assert s.query(Dataset).count() == 0
    with app_client() as big:  # stored under a larger limit ...
        ids = [
            big.post("/v1/datasets", files=[("files", (p.name, p.read_bytes()))]).json()["id"]
            for p in (E1, E2)
        ]
        big.app.state.jobs.settings = big.app.state.settings.model_copy(update={"max_stations": 4})
        body = {"reference": {"dataset": ids[0]}, "epochs": [{"dataset": ids[1]}]}
        assert_problem(big.post("/v1/batches", json=body), 422, "the limit is 4")  # ... refused


def test_pages_of_datasets_and_stations(client) -> None:
    first = client.get("/v1/datasets", params={"limit": 2})
    assert len(first.json()) == 2 and first.headers["x-next-cursor"] == "2"
    rest = client.get("/v1/datasets", params={"limit": 10, "cursor": "2"})
    assert len(rest.json()) == len(SAMPLE_DATASETS) - 2 and "x-next-cursor" not in rest.headers
    ids = [d["id"] for d in first.json() + rest.json()]
    assert len(set(ids)) == len(SAMPLE_DATASETS)
    sinex = next(d for d in first.json() + rest.json() if d["n_stations"] == 4)
    page = client.get(f"/v1/datasets/{sinex['id']}/stations", params={"limit": 3}).json()
    assert [s["id"] for s in page["stations"]] == ["ALIC", "BRDW", "CEDU"]
    assert page["total"] == 4 and page["next_cursor"] == "3"
    last = client.get(
        f"/v1/datasets/{sinex['id']}/stations", params={"limit": 3, "cursor": page["next_cursor"]}
    ).json()
    assert [s["id"] for s in last["stations"]] == ["CNWD"] and last["next_cursor"] is None
    assert_problem(client.get("/v1/datasets", params={"limit": 0}), 422, "query.limit")


# --- 8: the contract ------------------------------------------------------------------------


def test_405_has_allow_and_unknown_v1_paths_need_the_key(app_client) -> None:
    with app_client(api_keys="k1") as c:
        r = c.delete("/v1/similarity", headers={"X-API-Key": "k1"})
        assert_problem(r, 405)
        assert r.headers["allow"] == "POST"
        assert_problem(c.get("/v1/no-such-thing"), 401)
        assert_problem(c.get("/v1/no-such-thing", headers={"X-API-Key": "wrong"}), 403)
        assert_problem(c.get("/v1/no-such-thing", headers={"X-API-Key": "k1"}), 404)
        assert c.get("/healthz").status_code == 200  # health stays open


def test_openapi_declares_the_problem_responses(client) -> None:
    spec = client.get("/openapi.json").json()
    for path, operations in spec["paths"].items():
        for method, op in operations.items():
            for status in ("404", "422", "500"):
                content = op["responses"][status]["content"]
                assert "application/problem+json" in content, (method, path, status)
            if path.startswith("/v1"):
                assert {"401", "403", "413", "429"} <= op["responses"].keys(), (method, path)
