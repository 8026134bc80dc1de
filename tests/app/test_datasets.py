"""Datasets: upload (atomic, size-limited), list, summary, stations as JSON and GeoJSON."""

from __future__ import annotations

from pathlib import Path

from app.db import Dataset
from geodesy.io import read_stations
from geodesy.samples import SAMPLE_DATASETS
from tests.app.conftest import (
    DATA,
    E1,
    E2,
    assert_problem,
)


def _upload(client, *paths: Path, **form):
    files = [("files", (p.name, p.read_bytes())) for p in paths]
    return client.post("/v1/datasets", files=files, data=form)


def test_samples_are_loaded(client) -> None:
    names = {d["name"]: d for d in client.get("/v1/datasets").json()}
    assert names["sinex/auspos_str1_excerpt.snx"]["n_stations"] == 4
    assert names["istanbul_1997-10.csv"]["format"] == "csv"


def test_upload_get_and_stations(client) -> None:
    r = _upload(client, DATA / "sinex" / "auspos_str1_excerpt.snx", name="auspos")
    assert r.status_code == 201, r.text
    ds = r.json()
    assert ds["format"] == "sinex" and ds["station_ids"] == ["ALIC", "BRDW", "CEDU", "CNWD"]
    assert client.get(f"/v1/datasets/{ds['id']}").json() == ds
    st = client.get(f"/v1/datasets/{ds['id']}/stations").json()
    lib = read_stations(DATA / "sinex" / "auspos_str1_excerpt.snx")
    assert st["stations"][0]["xyz_m"] == lib.xyz[0].tolist()
    gj = client.get(f"/v1/datasets/{ds['id']}/stations", params={"format": "geojson"}).json()
    assert gj["type"] == "FeatureCollection" and len(gj["features"]) == 4
    lon, lat, _ = gj["features"][0]["geometry"]["coordinates"]
    assert (
        abs(lon - (133 + 53 / 60 + 7.9 / 3600)) < 1e-3
        and abs(lat + (23 + 40 / 60 + 12.4 / 3600)) < 1e-3
    )  # SITE/ID
    assert gj["features"][0]["properties"]["x_m"] == lib.xyz[0, 0]


def test_time_series_dataset(client) -> None:
    r = _upload(client, DATA / "ngl" / "AREQ.IGS08.txyz2")
    assert r.status_code == 201, r.text
    ds = r.json()
    assert ds["format"] == "txyz2" and ds["station_ids"] == ["AREQ"] and ds["epoch"] is None
    assert_problem(
        client.get(f"/v1/datasets/{ds['id']}/stations"), 422, "is a time series: give an epoch"
    )
    one = client.get(f"/v1/datasets/{ds['id']}/stations", params={"epoch": "1996-01-03"}).json()
    assert one["stations"][0]["xyz_m"][0] == 0.194282671007884e07


def test_bad_file_is_rejected_and_nothing_is_kept(client, tmp_path: Path) -> None:
    bad = tmp_path / "broken.csv"
    bad.write_text(
        "station,x_m,y_m,z_m,cov_xx_m2,cov_xy_m2,cov_xz_m2,cov_yy_m2,cov_yz_m2,cov_zz_m2\nA,1,2,x,1,0,0,1,0,1\n"
    )
    before = len(client.get("/v1/datasets").json())
    body = assert_problem(_upload(client, bad), 422, "broken.csv, line 2, field 'z_m'")
    assert body["error"] == "StationFileError"
    assert len(client.get("/v1/datasets").json()) == before
    root = client.app.state.store.root
    assert len(list(root.iterdir())) == before and not list(root.parent.glob("tmp-*"))


def test_not_found_and_bad_requests(client) -> None:
    assert_problem(client.get("/v1/datasets/0123456789abcdef0123456789abcdef"), 404)
    assert_problem(client.get("/v1/datasets/../../etc/passwd"), 404)
    assert_problem(client.post("/v1/datasets", data={"name": "x"}), 422)
    assert_problem(
        _upload(client, DATA / "istanbul_1997-10.csv", format="shapefile"), 422, "unknown format"
    )


def test_upload_over_the_limit_is_413_while_streaming(app_client) -> None:
    with app_client(max_upload_mb=0.01) as c:
        big = b"x" * 50_000
        assert_problem(c.post("/v1/datasets", files=[("files", ("big.csv", big))]), 413)

        def chunks():  # no Content-Length: the limit is enforced on the bytes that arrive
            boundary = (
                b'--b\r\nContent-Disposition: form-data; name="files"; filename="a.csv"\r\n\r\n'
            )
            yield boundary
            for _ in range(100):
                yield b"y" * 10_000

        r = c.post(
            "/v1/datasets",
            content=chunks(),
            headers={"content-type": "multipart/form-data; boundary=b"},
        )
        assert_problem(r, 413)
        with c.app.state.db.session() as s:
            assert s.query(Dataset).count() == len(SAMPLE_DATASETS)  # only the samples


def test_files_of_different_formats_are_read_each_in_its_own(client) -> None:
    """A tenv3 and a PBO .pos series in one upload (the first file's format was applied
    to both: "line 1, field 'n0': expected at least 23 fields"), as read_stations reads
    the pair."""
    names = ("LHAS.tenv3", "P156.pbo.final_igs08.pos")
    files = [("files", (n, (DATA / "timeseries" / n).read_bytes())) for n in names]
    r = client.post("/v1/datasets", files=files)
    assert r.status_code == 201, r.text
    assert r.json()["format"] == "tenv3+pos" and r.json()["station_ids"] == ["LHAS", "P156"]
    at = client.get(f"/v1/datasets/{r.json()['id']}/stations", params={"epoch": "2006-06-15"})
    assert at.status_code == 200, at.text
    expected = read_stations([DATA / "timeseries" / n for n in names], epoch="2006-06-15")
    assert [s["id"] for s in at.json()["stations"]] == list(expected.ids)
    assert [s["xyz_m"] for s in at.json()["stations"]] == expected.xyz.tolist()
    no_epoch = client.get(f"/v1/datasets/{r.json()['id']}/stations")
    assert_problem(no_epoch, 422, "give an epoch")


# limits and pages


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
