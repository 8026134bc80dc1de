"""Input an attacker would send (issue 22): it is stored as given or refused with a
problem document naming it, never turned into something else (both databases)."""

from __future__ import annotations

import copy
import time

import numpy as np
import pytest

from app.db import Dataset
from geodesy.samples import SAMPLE_DATASETS
from tests.app.conftest import (
    CAMERAS,
    E1,
    POINTS,
    assert_problem,
    post_similarity,
    upload_series,
)

LEVELS = {
    "horizontal_mm": {"warning": 10, "alarm": 20},
    "vertical_mm": {"warning": 30, "alarm": 60},
}
SMUGGLED = "E,4233187,2308228,4161469,1e-6,0,0,1e-6,0,1e-6,\nS00"


def _epoch(ids: list[str], epoch: str) -> dict:
    xyz = [
        [4233187.0, 2308228.0, 4161469.0],
        [4233287.0, 2308228.0, 4161369.0],
        [4233187.0, 2308428.0, 4161469.0],
        [4233087.0, 2308128.0, 4161569.0],
    ]
    cov = [[1e-6, 0, 0], [0, 1e-6, 0], [0, 0, 1e-6]]
    return {
        "epoch": epoch,
        "stations": [{"id": sid, "xyz": xyz[k], "cov": cov} for k, sid in enumerate(ids)],
    }


def test_station_ids_are_stored_as_given_never_parsed_again(client) -> None:
    """A comma, a quote or a leading # in an id stay in the id: the inline epoch is stored
    as a station CSV with quoted ids, not joined with commas."""
    ids = ["E,4233187,2308228,4161469,1e-6,0,0,1e-6,0,1e-6,", "#S00", 'Q"1', "S03"]
    r = client.post("/v1/networks", json={"name": "ids", "thresholds": LEVELS})
    url = f"/v1/networks/{r.json()['id']}"
    for epoch in ("2025-01-01", "2025-01-02"):
        r = client.post(f"{url}/epochs", json=_epoch(ids, epoch))
        assert r.status_code == 201, r.text
    status = client.get(f"{url}/status").json()
    assert sorted(s["id"] for s in status["stations"]) == sorted(ids)
    ds = r.json()["dataset"]
    listed = client.get(f"/v1/datasets/{ds}/stations").json()["stations"]
    assert [s["id"] for s in listed] == ids


@pytest.mark.parametrize(
    ("bad", "fragment"),
    [
        (SMUGGLED, "holds a control character"),
        ("S\x0000", "holds a control character"),
        ("S\t1", "holds a control character"),
        ("x" * 65, "at most 64 characters"),
    ],
)
def test_station_ids_that_cannot_be_kept_are_refused(client, bad: str, fragment: str) -> None:
    r = client.post("/v1/networks", json={"name": "bad-ids", "thresholds": LEVELS})
    url = f"/v1/networks/{r.json()['id']}"
    ids = ["S01", "S02", "S03", bad]
    assert_problem(client.post(f"{url}/epochs", json=_epoch(ids, "2025-01-01")), 422, fragment)
    assert client.get(url).json()["epochs"] == 0  # nothing kept: the next epoch is the first
    ok = client.post(f"{url}/epochs", json=_epoch(["S01", "S02", "S03", "S04"], "2025-01-01"))
    assert ok.status_code == 201, ok.text
    assert_problem(client.post("/v1/similarity", json={
        "source": _epoch(ids, "2025-01-01"), "target": _epoch(ids, "2025-01-02")
    }), 422, fragment)  # fmt: skip


@pytest.mark.parametrize("epoch", ["9999-12-31T23:59:59-14:00", "0001-01-01T00:00:00+14:00"])
def test_epochs_a_datetime_cannot_hold_are_refused(client, epoch: str) -> None:
    """Their UTC time is outside the years 1-9999 (they gave 500 at every entry point)."""
    ids = ["S01", "S02", "S03", "S04"]
    body = {"source": _epoch(ids, epoch), "target": _epoch(ids, "2025-01-02")}
    assert_problem(client.post("/v1/similarity", json=body), 422, "outside the years 1-9999")
    r = client.post("/v1/networks", json={"name": "far", "thresholds": LEVELS})
    url = f"/v1/networks/{r.json()['id']}"
    assert_problem(client.post(f"{url}/epochs", json=_epoch(ids, epoch)), 422, "1-9999")
    csv = "station,x_m,y_m,z_m,sx_m,sy_m,sz_m,rxy,rxz,ryz,epoch\n"
    csv += "".join(f"{s},4233187,2308228,416146{k},0.001,0.001,0.001,0,0,0,{epoch}\n"
                   for k, s in enumerate(ids))  # fmt: skip
    up = client.post("/v1/datasets", files=[("files", ("far.csv", csv.encode()))])
    assert_problem(up, 422, "1-9999")
    assert all(d["name"] != "far.csv" for d in client.get("/v1/datasets").json())


def test_a_runaway_estimate_is_bounded(client) -> None:
    """`tol` 1e-300 without conditioning never converges: the iteration cap (at most
    1,000) ends it with a 422 (it ran for ever); a larger cap is refused."""
    rng = np.random.default_rng(1)
    xyz = np.array([4233187.0, 2308228.0, 4161469.0]) + rng.uniform(-5e3, 5e3, (50, 3))

    def epoch(x):
        return {"stations": [{"id": f"S{k}", "xyz": x[k].tolist(), "sigma": [0.002] * 3,
                              "corr": [0, 0, 0]} for k in range(len(x))]}  # fmt: skip

    moved = xyz + rng.normal(0, 0.002, xyz.shape)
    runaway = {"conditioning": False, "tol": 1e-300, "max_iter": 1000, "method": "gauss_newton"}
    started = time.perf_counter()
    r = client.post(
        "/v1/similarity", json={"source": epoch(xyz), "target": epoch(moved), **runaway}
    )
    assert_problem(r, 422, "did not converge in 1000 iterations")
    assert time.perf_counter() - started < 60  # 1.7 s here
    too_many = {**runaway, "max_iter": 10**9}
    r = client.post(
        "/v1/similarity", json={"source": epoch(xyz), "target": epoch(moved), **too_many}
    )
    assert_problem(r, 422, "max_iter", "less than or equal to 1000")


def test_one_coordinate_rule_for_uploads_and_inline_epochs(client) -> None:
    """A coordinate of 1e308 is refused at upload, as inline (it was stored, and made a
    whole batch fail with an internal error)."""
    csv = "station,x_m,y_m,z_m,sx_m,sy_m,sz_m,rxy,rxz,ryz\n"
    csv += "A,4e6,1e6,4.8e6,0.01,0.01,0.01,0,0,0\nB,1e308,1e6,4.8e6,0.01,0.01,0.01,0,0,0\n"
    up = client.post("/v1/datasets", files=[("files", ("huge.csv", csv.encode()))])
    assert_problem(up, 422, "station 'B'", "at most 1e+12 in magnitude")
    ids = ["S01", "S02", "S03", "S04"]
    body = {"source": _epoch(ids, "2025-01-01"), "target": _epoch(ids, "2025-01-02")}
    body["target"]["stations"][1]["xyz"][0] = 1e308
    assert_problem(client.post("/v1/similarity", json=body), 422, "station 'S02'", "1e+12")


def test_text_that_postgresql_cannot_hold_is_refused(client) -> None:
    """NUL and over-long text are 422 before they reach the database (500 on PostgreSQL)."""
    r = client.post("/v1/networks", json={"name": "a\x00b", "thresholds": LEVELS})
    assert_problem(r, 422, "name")
    csv = b"station,x_m,y_m,z_m,sx_m,sy_m,sz_m,rxy,rxz,ryz\nA,4e6,1e6,4.8e6,0.01,0.01,0.01,0,0,0\n"
    for name in ("x" * 201, "a\x00b"):
        up = client.post("/v1/datasets", files=[("files", ("a.csv", csv))], data={"name": name})
        assert_problem(up, 422, "name")
    up = client.post("/v1/datasets", files=[("files", ("x" * 250 + ".csv", csv))])
    assert_problem(up, 422, "a file name must be printable text")
    r = client.post("/v1/networks", json={"name": "deep", "thresholds": LEVELS})
    url = f"/v1/networks/{r.json()['id']}/epochs"
    deep = client.post(url, content=b"[" * 5000, headers={"Content-Type": "application/json"})
    assert_problem(deep, 422, "nested too deeply")
    for path in ("/v1/jobs/a%00b", f"{url.rsplit('/', 1)[0]}/timeseries?station=S%00"):
        assert_problem(client.get(path), 400, "control character")


def test_degenerate_triangulations_are_4xx(client) -> None:
    """They gave 500: a plane seen edge-on (normal 1e308 x), a noise of 1e308 px, and six
    copies of one correspondence to estimate a homography from."""
    body = {**CAMERAS, "points": POINTS}
    edge_on = {**body, "plane": {"normal": [1e308, 0, 1], "distance": 5}}
    assert_problem(client.post("/v1/triangulations", json=edge_on), 422, "rays of point 0")
    noisy = {**body, "sigma_px": 1e308}
    assert_problem(client.post("/v1/triangulations", json=noisy), 422, "sigma_px")
    same = [{"id": f"p{k}", "p1": [1, 2], "p2": [-50, 2]} for k in range(6)]
    copies = {**body, "points": same, "estimate_plane": True}
    assert_problem(client.post("/v1/triangulations", json=copies), 422, "do not determine")


# bad values are a 422 naming the field, not a 500


def test_bad_epochs_are_422_naming_the_field(client) -> None:
    ts = upload_series(client)
    body = {"source": {"dataset": ts, "epoch": "xx"}, "target": {"dataset": ts, "epoch": "2019.5"}}
    assert_problem(client.post("/v1/analyses", json=body), 422, "body.source.epoch", "'xx'")
    for bad, words in (("", "at least 1"), ("garbage", "'garbage'"), ("nan", "1900 and 2200")):
        r = client.get(f"/v1/datasets/{ts}/stations", params={"epoch": bad})
        assert_problem(r, 422, words)
    r = client.get(f"/v1/datasets/{ts}/stations", params={"epoch": "1e308"})
    assert_problem(r, 422, "between 1900 and 2200")


def test_a_batch_epoch_that_fails_is_an_error_row(client, datasets) -> None:
    ts = upload_series(client)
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

    assert_problem(post_similarity(client, huge_cov), 422, "station 0 ('IST1')")

    def huge_xyz(body):
        body["source"]["stations"][0]["xyz"] = [1e308, 1e308, 1e308]

    body = assert_problem(post_similarity(client, huge_xyz), 422, "station 'IST1'", "at most 1e+12")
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


# strict types and bounded strings


@pytest.mark.parametrize(
    ("field", "value"), [("alpha", "0.05"), ("tol", True), ("max_iter", "3"), ("max_iter", 2.5)]
)
def test_numbers_are_strict(client, field: str, value) -> None:
    r = post_similarity(client, lambda body: body.update({field: value}))
    assert_problem(r, 422, f"body.{field}")


def test_strings_are_bounded_and_ids_unique(client) -> None:
    def long_frame(body):
        body["source"]["frame"] = "x" * 100_000

    r = post_similarity(client, long_frame)
    assert_problem(r, 422, "body.source.frame")
    assert len(r.content) < 10_000  # the megabyte is not echoed back
    dup = copy.deepcopy(POINTS)
    dup[1]["id"] = "a"
    r = client.post("/v1/triangulations", json={**CAMERAS, "points": dup})
    assert_problem(r, 422, "duplicate point id 'a'")
