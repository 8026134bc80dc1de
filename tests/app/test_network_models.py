"""Networks against each station's expected trajectory (in-process service, both
databases): training, the fit at the first epoch after the window, no_model, a refit when
an epoch of the window arrives late, velocities from the trajectories."""

from __future__ import annotations

import datetime as dt

import numpy as np
import pytest

from geodesy.epochs import decimal_year
from geodesy.frames import ecef2enu_matrix, ecef2geodetic
from geodesy.io import VELOCITY_COLUMNS
from geodesy.report.monitoring import render_monitoring_html
from geodesy.samples import synthetic_moving_network
from geodesy.stations import StationSet
from tests.app.conftest import assert_problem
from tests.sinex_text import sinex_text

LEVELS = {
    "horizontal_mm": {"warning": 10, "alarm": 15},
    "vertical_mm": {"warning": 30, "alarm": 45},
}
TRAINING = {"start": "2020-01-01", "end": "2021-07-01"}
END = decimal_year(dt.date(2021, 7, 2))  # the window takes in the whole of its last day
SPARSE = "S05"  # in only 6 epochs of the training window


def _json(sset: StationSet) -> dict:
    return {
        "epoch": repr(sset.epoch),
        "stations": [
            {"id": i, "xyz": sset.xyz[k].tolist(), "cov": sset.cov[k].tolist()}
            for k, i in enumerate(sset.ids)
        ],
    }


@pytest.fixture(scope="module")
def weekly() -> tuple[list[StationSet], np.ndarray]:
    """3 years of the synthetic moving network, one epoch a week (nothing happens in
    them: the step and the creep come later); S05 is left out of the training window
    but for its first 6 epochs."""
    net = synthetic_moving_network(years=3.0)
    out = []
    for k, e in enumerate(net.epochs[::7]):
        if k >= 6 and (e.epoch or 0) <= 2021.5:
            e = e.subset(tuple(s for s in e.ids if s != SPARSE))
        out.append(e)
    return out, net.velocities_enu_mm_per_yr


def test_a_trajectory_network_trains_fits_and_monitors(client, weekly) -> None:
    epochs, velocities = weekly
    r = client.post(
        "/v1/networks",
        json={
            "name": "moving",
            "thresholds": LEVELS,
            "reference": {"model": "trajectory", "training": TRAINING},
        },
    )
    assert r.status_code == 201, r.text
    net = r.json()
    assert net["reference"] == {
        "model": "trajectory",
        "dataset": None,
        "training_start": 2020.0,
        "training_end": pytest.approx(END, abs=1e-9),  # the whole of 2021-07-01
        "noise": "flicker+white",
        "refit_every_days": None,
        "fitted_epoch": None,
    }
    assert net["persistence"] == {"epochs": 3, "of": 5}
    url = f"/v1/networks/{net['id']}"
    late = 40  # a training epoch that arrives after the fit
    for k, e in enumerate(epochs):
        if k == late:
            continue
        r = client.post(f"{url}/epochs", json=_json(e))
        assert r.status_code == 201, (k, r.text)
        out = r.json()
        in_training = (e.epoch or 0) <= END
        assert (out["analysis"] is None) == in_training, k
        if in_training:
            status = client.get(f"{url}/status").json()
            assert status["stations"] == [] and status["reference"]["fitted_epoch"] is None
    first_after = next(e.epoch for e in epochs if (e.epoch or 0) > END)
    fitted = client.get(url).json()["reference"]["fitted_epoch"]
    assert fitted == pytest.approx(first_after, abs=1e-5)

    status = client.get(f"{url}/status").json()
    states = {s["id"]: s for s in status["stations"]}
    assert states[SPARSE]["state"] == "no_model"
    assert states[SPARSE]["reason"] == (
        "6 epochs over 0.10 yr in the training window; the trajectory needs 10 over 1 yr"
    )
    for k in range(12):
        sid = f"S{k:02d}"
        if sid == SPARSE:
            continue
        st = states[sid]
        assert st["state"] in ("ok", "moved") and st["velocity_model"].startswith("trajectory")
        z = (np.array(st["velocity_enu_mm_per_yr"]) - velocities[k]) / np.array(
            st["velocity_sigma_enu_mm_per_yr"]
        )
        assert np.all(np.abs(z) < 4), (sid, z)
    alerts = client.get(f"{url}/alerts").json()
    assert all(a["state"] in ("ok", "moved") for a in alerts), [
        (a["station"], a["state"], a["displacement_enu_mm"])
        for a in alerts
        if a["state"] not in ("ok", "moved")
    ]
    assert all(a["epoch"] > END for a in alerts)  # none from the training window
    series = client.get(f"{url}/timeseries", params={"station": "S00"}).json()["points"]
    with_s00 = [k for k, e in enumerate(epochs) if "S00" in e.ids]
    assert len(series) == len(with_s00) - (late in with_s00)
    training = [p for p in series if p["epoch"] <= END]
    assert training and {p["state"] for p in training} == {"training"}
    # the deviations from the expected trajectory stay within a few mm (moving tens of mm)
    assert max(np.hypot(*p["displacement_enu_mm"][:2]) for p in series) < 10

    # where the trajectory expects S00 (at its epochs: fewer than 400), and its position
    # in the network's datum: the expected position plus the deviation
    expected = client.get(f"{url}/timeseries", params={"station": "S00"}).json()["expected"]
    assert expected["model"] == "trajectory"
    assert expected["epochs"] == [p["epoch"] for p in series]
    for p, offset in zip(series, expected["offset_enu_mm"], strict=True):
        np.testing.assert_allclose(
            p["position_enu_mm"], np.add(offset, p["displacement_enu_mm"]), atol=1e-9
        )
    # the prediction band widens away from the training window (flicker noise)
    sigma = np.array(expected["sigma_enu_mm"])
    assert np.all(sigma[-1] > 1.5 * sigma[len(sigma) // 2 - 20])

    # the report (geodesy monitor report) draws the training epochs too, and every
    # station with a model against its trajectory
    report = client.app.state.networks.report(net["id"])
    assert set(report.tracks) == {f"S{k:02d}" for k in range(12)} - {SPARSE}
    assert report.training_yr == (2020.0, pytest.approx(END, abs=1e-9))
    html = render_monitoring_html(report)
    assert "S00" in html and html.count("data:image/png;base64") >= 12

    # the epoch of the window that came late refits the model: every epoch analysed anew
    r = client.post(f"{url}/epochs", json=_json(epochs[late]))
    assert r.status_code == 201, r.text
    assert r.json()["alerts"] == []
    info = client.get(url).json()
    # (the model still applies from the first epoch after the window)
    assert info["reference"]["fitted_epoch"] == pytest.approx(first_after, abs=1e-5)
    assert info["epochs"] == len(epochs)
    again = client.get(f"{url}/timeseries", params={"station": "S00"}).json()["points"]
    assert len(again) == len(with_s00)
    assert {p["state"] for p in again if p["epoch"] <= END} == {"training"}
    assert client.get(f"{url}/status").json()["latest_epoch"] == pytest.approx(epochs[-1].epoch)


def _refit_network(client, epochs: list[StationSet], name: str) -> str:
    body = {
        "name": name,
        "thresholds": LEVELS,
        "reference": {
            "model": "trajectory",
            "training": TRAINING,
            "noise": "white",
            "refit_every_days": 182.5,
        },
    }
    r = client.post("/v1/networks", json=body)
    assert r.status_code == 201, r.text
    url = f"/v1/networks/{r.json()['id']}"
    for e in epochs:
        r = client.post(f"{url}/epochs", json=_json(e))
        assert r.status_code == 201, r.text
    return url


def test_refits_in_order_and_in_one_backfill_agree(client, weekly) -> None:
    """Re-estimation every half year, epochs every three weeks: ingested in order (each
    refit at its epoch, on the stored data without its held alarms), or with one
    training epoch last (one backfill: every model refitted, every epoch analysed
    again): the same models, states, series and alerts."""
    epochs = weekly[0][::3]
    late = 5
    url = _refit_network(client, epochs, "in-order")
    other = _refit_network(client, [e for k, e in enumerate(epochs) if k != late], "late")
    before = client.get(other).json()["reference"]["fitted_epoch"]
    assert client.post(f"{other}/epochs", json=_json(epochs[late])).status_code == 201
    a, b = client.get(url).json(), client.get(other).json()
    # the first epoch after 2021-07-01 (2021.51), then the first 182.5 days or more
    # after the last fit, 3 weeks apart: 2022.05, 2022.59 (the data end at 2023.0)
    fitted = a["reference"]["fitted_epoch"]
    assert a["reference"]["refit_every_days"] == 182.5 and 2022.5 < fitted < 2022.65
    assert b["reference"]["fitted_epoch"] == fitted == before
    sa, sb = client.get(f"{url}/status").json(), client.get(f"{other}/status").json()
    for x, y in zip(sa["stations"], sb["stations"], strict=True):
        assert (x["id"], x["state"]) == (y["id"], y["state"])
        np.testing.assert_allclose(x["displacement_enu_mm"], y["displacement_enu_mm"], atol=1e-9)
        np.testing.assert_allclose(x["velocity_enu_mm_per_yr"], y["velocity_enu_mm_per_yr"])
        if x["state"] != "no_model":  # the velocity of the latest fit, on all the data
            assert x["velocity_model"].startswith("trajectory, white noise")
    series = [client.get(f"{u}/timeseries", params={"station": "S03"}).json() for u in (url, other)]
    for p, q in zip(series[0]["points"], series[1]["points"], strict=True):  # to round-off
        assert (p["epoch"], p["state"], p["raw_state"]) == (q["epoch"], q["state"], q["raw_state"])
        np.testing.assert_allclose(p["displacement_enu_mm"], q["displacement_enu_mm"], atol=1e-9)
    alerts = [
        [(z["station"], z["epoch"], z["state"]) for z in client.get(f"{u}/alerts").json()]
        for u in (url, other)
    ]
    assert alerts[0] == alerts[1]


def test_reference_requests_that_cannot_work_are_refused(client) -> None:
    base = {"name": "x", "thresholds": LEVELS}
    for reference, fragment in [
        ({"model": "trajectory"}, "needs a training window"),
        ({"model": "epoch", "training": TRAINING}, "has no training window"),
        ({"model": "mean", "training": TRAINING, "dataset": "abc"}, "no dataset"),
        ({"model": "trajectory", "training": {"start": "2021-01-01", "end": "2020-01-01"}}, "start < end"),
        ({"model": "velocities"}, "needs the dataset"),
        ({"model": "epoch", "refit_every_days": 30}, "not fitted: no refit_every_days"),
        ({"model": "mean", "training": TRAINING, "refit_every_days": 0.5}, "greater than or equal to 1"),
    ]:  # fmt: skip
        assert_problem(
            client.post("/v1/networks", json={**base, "reference": reference}), 422, fragment
        )
    nope = {**base, "reference": {"model": "velocities", "dataset": "nope"}}
    assert_problem(client.post("/v1/networks", json=nope), 404, "no dataset 'nope'")
    bad = {**base, "persistence": {"epochs": 4, "of": 3}}
    assert_problem(client.post("/v1/networks", json=bad), 422, "at most")


def test_a_velocities_network_takes_the_sinex_velocities(client, weekly, tmp_path) -> None:
    """The positions of 2021-01-01 and the simulated velocities as a SINEX: every later
    epoch is analysed against them propagated; the status gives the file's velocities."""
    epochs, velocities = weekly
    day = min(epochs, key=lambda e: abs((e.epoch or 0) - 2021.0013))  # 2021-01-01 12:00
    lon, lat, _ = ecef2geodetic(day.xyz)
    R = ecef2enu_matrix(lon, lat)
    index = [int(s[1:]) for s in day.ids]
    v_xyz = 1e-3 * np.einsum("nji,nj->ni", R, velocities[index])
    n = len(day)
    cov = np.zeros((6 * n, 6 * n))
    for k in range(n):
        cov[6 * k : 6 * k + 3, 6 * k : 6 * k + 3] = 4e-6 * np.eye(3)  # 2 mm: one day
        cov[6 * k + 3 : 6 * k + 6, 6 * k + 3 : 6 * k + 6] = 1e-8 * np.eye(3)  # 0.1 mm/yr
    text = sinex_text(list(day.ids), day.xyz, cov, epoch="21:001:43200", velocities=v_xyz)
    ds = client.post("/v1/datasets", files=[("files", ("vel.snx", text.encode()))]).json()
    body = {"name": "vel", "thresholds": LEVELS, "reference": {"model": "velocities"}}
    assert_problem(client.post("/v1/networks", json=body), 422, "needs the dataset")
    body["reference"]["dataset"] = ds["id"]
    r = client.post("/v1/networks", json=body)
    assert r.status_code == 201, r.text
    assert r.json()["reference"]["model"] == "velocities"
    url = f"/v1/networks/{r.json()['id']}"
    later = [e for e in epochs if (e.epoch or 0) > 2021.1][::3]
    for e in later:
        r = client.post(f"{url}/epochs", json=_json(e))
        assert r.status_code == 201, r.text
        assert r.json()["analysis"] is not None  # no training: every epoch is analysed
    status = client.get(f"{url}/status").json()
    for st in status["stations"]:
        assert st["velocity_model"].startswith("supplied")
        np.testing.assert_allclose(
            st["velocity_enu_mm_per_yr"], velocities[int(st["id"][1:])], atol=1e-6
        )
        np.testing.assert_allclose(st["velocity_sigma_enu_mm_per_yr"], 0.1, rtol=1e-6)
    # against the stations' own velocities the seasons and the flicker noise are left
    # (tens of mm/yr of motion are gone): a few mm, no alarm in two years
    alerts = client.get(f"{url}/alerts").json()
    assert not [a for a in alerts if a["state"] == "alarm"], alerts
    for st in status["stations"]:
        assert np.hypot(*st["displacement_enu_mm"][:2]) < 15, st
    # a SINEX without velocities is refused, naming what it lacks
    plain = sinex_text(list(day.ids), day.xyz, 4e-6 * np.eye(3 * n))
    ds2 = client.post("/v1/datasets", files=[("files", ("pos.snx", plain.encode()))]).json()
    body["reference"]["dataset"] = ds2["id"]
    assert_problem(client.post("/v1/networks", json=body), 422, "sites without VELX/VELY/VELZ")
    # the same positions and velocities as a station velocity CSV (at the SINEX's epoch,
    # 2021-01-01 12:00): the same analyses
    rows = ["station,x_m,y_m,z_m,sx_m,sy_m,sz_m,rxy,rxz,ryz,epoch," + ",".join(VELOCITY_COLUMNS)]
    for k, sid in enumerate(day.ids):
        cells = [*day.xyz[k], 0.002, 0.002, 0.002, 0, 0, 0, 2021 + 0.5 / 365]
        cells += [*velocities[index[k]], 0.1, 0.1, 0.1]
        rows.append(",".join([sid, *(repr(float(c)) for c in cells)]))
    table = "\n".join(rows).encode()
    ds3 = client.post("/v1/datasets", files=[("files", ("vel.csv", table))]).json()
    body = {**body, "name": "vel-csv", "reference": {"model": "velocities", "dataset": ds3["id"]}}
    r = client.post("/v1/networks", json=body)
    assert r.status_code == 201, r.text
    url3 = f"/v1/networks/{r.json()['id']}"
    for e in later:
        assert client.post(f"{url3}/epochs", json=_json(e)).status_code == 201
    again = client.get(f"{url3}/status").json()
    for a, b in zip(status["stations"], again["stations"], strict=True):
        assert a["id"] == b["id"] and a["state"] == b["state"]
        # to the digits of the SINEX text (its positions and velocities, nm)
        np.testing.assert_allclose(b["displacement_enu_mm"], a["displacement_enu_mm"], atol=1e-4)
        np.testing.assert_allclose(
            b["velocity_enu_mm_per_yr"], a["velocity_enu_mm_per_yr"], atol=1e-6
        )
    # a station CSV without the velocity columns is refused, naming the uploaded file
    bare = "\n".join(line.rsplit(",", 7)[0] for line in rows).encode()
    ds4 = client.post("/v1/datasets", files=[("files", ("positions.csv", bare))]).json()
    body["reference"]["dataset"] = ds4["id"]
    assert_problem(
        client.post("/v1/networks", json=body), 422, "positions.csv, line 1: missing column(s)"
    )
