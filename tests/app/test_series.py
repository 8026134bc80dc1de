"""POST /v1/series/fit: short series answered at once, long ones as jobs; the library's numbers."""

from __future__ import annotations

from pathlib import Path

from geodesy.timeseries import find_steps, fit_trajectory, midas_velocity, read_series
from geodesy.timeseries.document import trajectory_document
from tests.app.conftest import DATA, assert_problem, wait_job

SERIES = DATA / "timeseries"


def _post(client, path: Path, **fields):
    return client.post(
        "/v1/series/fit", files={"file": (path.name, path.read_bytes())}, data=fields
    )


def test_a_short_series_is_fitted_at_once(client) -> None:
    path = SERIES / "MXTM.NA.tenv3"
    r = _post(client, path, noise="flicker+white", steps="2017-09-19")
    assert r.status_code == 201, r.text
    out = r.json()
    s = read_series(path)
    fit = fit_trajectory(s, noise="flicker+white", steps=["2017-09-19"])
    expected = trajectory_document(fit, midas_velocity(s, steps=["2017-09-19"]))
    assert out["result"]["velocity_mm_per_yr"] == expected["velocity_mm_per_yr"]
    assert out["result"]["velocity_sigma_mm_per_yr"] == expected["velocity_sigma_mm_per_yr"]
    assert out["result"]["midas_velocity_mm_per_yr"] == expected["midas_velocity_mm_per_yr"]
    assert client.get(f"/v1/series/fits/{out['id']}").json() == out


def test_a_step_search(client) -> None:
    """find_steps: MXTM's Puebla earthquake (2017-09-19 18:14 UTC) is found within three
    days after it, as the library finds it; without the option the fields are null."""
    path = SERIES / "MXTM.NA.tenv3"
    r = _post(client, path, noise="flicker+white", find_steps="true")
    assert r.status_code == 201, r.text
    out = r.json()["result"]
    search = find_steps(read_series(path), noise="flicker+white")
    assert [st["epoch"] for st in out["steps_found"]] == [st.epoch for st in search.steps]
    assert 0 < out["steps_found"][0]["epoch"] - 2017.7151 < 3.5 / 365  # 2017-09-19 00:00
    assert out["step_penalty"] == search.penalty
    assert out["velocity_mm_per_yr"] == search.trajectory.velocity_mm_per_yr.tolist()
    plain = _post(client, path, noise="white").json()["result"]
    assert plain["steps_found"] is None and plain["step_penalty"] is None


def test_a_long_series_is_a_job(app_client) -> None:
    path = SERIES / "P156.pbo.final_igs08.pos"
    with app_client(sync_series_records=100) as c:
        r = _post(c, path, noise="flicker+white", periods="1")
        assert r.status_code == 202 and r.headers["location"] == f"/v1/jobs/{r.json()['id']}"
        job = wait_job(c, r.json()["id"])
        assert job["state"] == "succeeded", job
        result = c.get(job["result_url"]).json()["result"]
    fit = fit_trajectory(read_series(path), noise="flicker+white", periods_yr=(1.0,))
    assert result["velocity_mm_per_yr"] == fit.velocity_mm_per_yr.tolist()
    assert result["station"] == "P156" and result["records"] == 3196


def test_bad_uploads_name_the_file_and_field(client, tmp_path: Path) -> None:
    bad = tmp_path / "LHAS.tenv"
    lines = (SERIES / "LHAS.tenv").read_text().splitlines()
    lines[2] = lines[2].replace("0.009757", "0.0x9757")
    bad.write_text("\n".join(lines) + "\n")
    body = assert_problem(_post(client, bad, noise="white"), 422, "LHAS.tenv, line 3, field 'east'")
    assert "/tmp" not in body["detail"]
    assert_problem(_post(client, SERIES / "LHAS.tenv", noise="pink"), 422, "noise")
    assert_problem(_post(client, SERIES / "LHAS.tenv", format="col"), 422, "format")
    assert_problem(_post(client, SERIES / "LHAS.tenv", periods="a,b"), 422, "periods")
    assert_problem(client.get("/v1/series/fits/nope"), 404)
    sinex = DATA / "sinex" / "BKG08457.SNX"  # not a series: the message keeps its words
    body = assert_problem(_post(client, sinex), 422, "BKG08457.SNX: line 1: the series format")
    assert "'series'" in body["detail"]


def test_steps_are_epochs_never_a_path_of_the_server(client) -> None:
    """The CLI reads a step list from a path; the service takes epochs only, so a path
    is a bad epoch and no file of the server is read."""
    r = _post(client, SERIES / "MXTM.NA.tenv3", noise="white", steps="/etc/passwd")
    assert r.status_code == 422 and "/etc/passwd" in r.text and "root" not in r.text
