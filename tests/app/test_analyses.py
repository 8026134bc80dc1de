"""Analyses (immediate and as jobs), displacement GeoJSON, batches (JSON and CSV), API keys."""

from __future__ import annotations

import csv
import io
from pathlib import Path

from geodesy import analyze_deformation
from geodesy.io import read_stations
from tests.app.conftest import DATA, assert_problem, wait_job


def test_small_analysis_answers_at_once(client, datasets) -> None:
    body = {
        "source": {"dataset": datasets["sinex/istanbul_1997-10.snx"]},
        "target": {"dataset": datasets["sinex/istanbul_1998-03.snx"]},
    }
    r = client.post("/v1/analyses", json=body)
    assert r.status_code == 201, r.text
    out = r.json()
    a, b = (
        read_stations(DATA / "istanbul_1997-10.csv"),
        read_stations(DATA / "istanbul_1998-03.csv"),
    )
    lib = analyze_deformation(a.xyz, b.xyz, a.cov, b.cov, ids=a.ids)
    assert out["result"]["moved_ids"] == list(lib.moved_ids)
    assert out["result"]["translation"] == lib.similarity.translation.tolist()
    assert client.get(f"/v1/analyses/{out['id']}").json() == out
    gj = client.get(
        f"/v1/analyses/{out['id']}/displacements.geojson", params={"exaggeration": 500}
    ).json()
    kinds = [f["properties"]["kind"] for f in gj["features"]]
    assert kinds.count("arrow") == kinds.count("ellipse95") == 5
    ring = next(f for f in gj["features"] if f["properties"]["kind"] == "ellipse95")["geometry"][
        "coordinates"
    ][0]
    assert ring[0] == ring[-1] and len(ring) == 37  # a closed polygon


def test_large_analysis_is_a_job(app_client) -> None:
    with app_client(sync_station_limit=2) as c:
        ids = {d["name"]: d["id"] for d in c.get("/v1/datasets").json()}
        r = c.post(
            "/v1/analyses",
            json={
                "source": {"dataset": ids["istanbul_1997-10.csv"]},
                "target": {"dataset": ids["istanbul_1998-03.csv"]},
                "detection": "none",
            },
        )
        assert r.status_code == 202 and r.headers["location"] == f"/v1/jobs/{r.json()['id']}"
        job = wait_job(c, r.json()["id"])
        assert job["state"] == "succeeded" and job["progress"] == 1.0
        result = c.get(job["result_url"]).json()["result"]
        assert result["detection"] == "none" and result["dof"] == 8


def test_time_series_at_two_epochs(client, tmp_path: Path) -> None:
    """Three one-station series form a network; the analysis compares two of their days."""
    lines = (DATA / "ngl" / "AREQ.IGS08.txyz2").read_text().splitlines()
    files = []
    for k, (code, dx) in enumerate((("AAA1", 0), ("AAA2", 50_000), ("AAA3", 90_000))):
        p = tmp_path / f"{code}.txyz2"
        rows = []  # the AREQ series, shifted in X and Z so that the three form a network
        for ln in lines:
            f = ln.replace("AREQ", code).split()
            f[3] = f"{float(f[3]) + dx:.15E}"
            f[5] = f"{float(f[5]) + 37_000 * k:.15E}"
            rows.append(" ".join(f))
        p.write_text("\n".join(rows) + "\n")
        files.append(("files", (p.name, p.read_bytes())))
    ds = client.post("/v1/datasets", files=files, data={"name": "series"}).json()
    assert ds["station_ids"] == ["AAA1", "AAA2", "AAA3"]
    body = {
        "source": {"dataset": ds["id"], "epoch": "1996-01-01"},
        "target": {"dataset": ds["id"], "epoch": "1996-01-05"},
        "detection": "none",
    }
    r = client.post("/v1/analyses", json=body)
    assert r.status_code == 201, r.text
    assert r.json()["result"]["dof"] == 2
    assert_problem(
        client.post("/v1/analyses", json={**body, "target": {"dataset": ds["id"]}}),
        422,
        "give an epoch",
    )


def test_batch_json_and_csv(client, datasets) -> None:
    body = {
        "reference": {"dataset": datasets["istanbul_1997-10.csv"]},
        "epochs": [
            {"dataset": datasets["istanbul_1998-03.csv"]},
            {"dataset": datasets["sinex/istanbul_1998-03.snx"]},
            {"dataset": datasets["sinex/auspos_str1_excerpt.snx"]},
        ],
    }
    r = client.post("/v1/batches", json=body)
    assert r.status_code == 202
    job = wait_job(client, r.json()["id"])
    assert job["state"] == "succeeded"
    out = client.get(job["result_url"]).json()
    rows = out["rows"]
    assert rows[0]["parameters"] == rows[1]["parameters"]  # CSV and SINEX of the same epoch
    assert rows[2]["error"].startswith("only 0 stations in common")
    text = client.get(job["result_url"] + "/results.csv").text
    table = list(csv.DictReader(io.StringIO(text)))
    assert float(table[0]["tx_m"]) == rows[0]["parameters"][0] and table[2]["error"]


def test_not_found(client) -> None:
    for path in (
        "/v1/analyses/abc",
        "/v1/jobs/abc",
        "/v1/batches/abc",
        "/v1/analyses/abc/displacements.geojson",
        "/v1/batches/abc/results.csv",
    ):
        assert_problem(client.get(path), 404)
    assert_problem(
        client.post(
            "/v1/analyses", json={"source": {"dataset": "0" * 32}, "target": {"dataset": "0" * 32}}
        ),
        404,
    )


def test_too_many_jobs_is_429(app_client) -> None:
    with app_client(max_queued_jobs=0) as c:
        ids = {d["name"]: d["id"] for d in c.get("/v1/datasets").json()}
        body = {
            "reference": {"dataset": ids["istanbul_1997-10.csv"]},
            "epochs": [{"dataset": ids["istanbul_1998-03.csv"]}],
        }
        assert_problem(c.post("/v1/batches", json=body), 429)


def test_api_keys(app_client, tmp_path: Path) -> None:
    keyfile = tmp_path / "keys"
    keyfile.write_text("second-key\n")
    with app_client(api_keys="first-key", api_keys_file=keyfile) as c:
        assert c.get("/healthz").status_code == 200 and c.get("/readyz").status_code == 200
        r = assert_problem(c.get("/v1/datasets"), 401)
        assert r["title"] == "Unauthorized"
        assert_problem(c.get("/v1/datasets", headers={"X-API-Key": "wrong"}), 403)
        assert c.get("/v1/datasets", headers={"X-API-Key": "first-key"}).status_code == 200
        assert c.get("/v1/datasets", headers={"X-API-Key": "second-key"}).status_code == 200
        assert_problem(c.post("/v1/similarity", json={}), 401)


def test_openapi_documents_units(client) -> None:
    spec = client.get("/openapi.json").json()
    props = spec["components"]["schemas"]["SimilarityResponse"]["properties"]
    assert (
        "(m)" in props["translation"]["description"]
        and "ppb" in props["scale_change_ppb"]["description"]
    )
    assert client.get("/docs").status_code == 200
