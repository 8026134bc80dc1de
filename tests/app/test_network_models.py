"""Networks against each station's expected trajectory (in-process service, both
databases): training, the fit at the first epoch after the window, no_model, a refit when
an epoch of the window arrives late, velocities from the trajectories."""

from __future__ import annotations

import numpy as np
import pytest

from geodesy.samples import synthetic_moving_network
from geodesy.stations import StationSet
from tests.app.conftest import assert_problem

LEVELS = {
    "horizontal_mm": {"warning": 10, "alarm": 15},
    "vertical_mm": {"warning": 30, "alarm": 45},
}
TRAINING = {"start": "2020-01-01", "end": "2021-07-01"}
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
        "training_start": 2020.0,
        "training_end": pytest.approx(2021.49589, abs=1e-5),
        "noise": "flicker+white",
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
        in_training = (e.epoch or 0) <= 2021.49589
        assert (out["analysis"] is None) == in_training, k
        if in_training:
            status = client.get(f"{url}/status").json()
            assert status["stations"] == [] and status["reference"]["fitted_epoch"] is None
    first_after = next(e.epoch for e in epochs if (e.epoch or 0) > 2021.49589)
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
    assert all(a["state"] in ("ok", "moved") for a in alerts), alerts
    assert all(a["epoch"] > 2021.49589 for a in alerts)  # none from the training window
    series = client.get(f"{url}/timeseries", params={"station": "S00"}).json()["points"]
    with_s00 = [k for k, e in enumerate(epochs) if "S00" in e.ids]
    assert len(series) == len(with_s00) - (late in with_s00)
    training = [p for p in series if p["epoch"] <= 2021.49589]
    assert training and {p["state"] for p in training} == {"training"}
    # the deviations from the expected trajectory stay within a few mm (moving tens of mm)
    assert max(np.hypot(*p["displacement_enu_mm"][:2]) for p in series) < 10

    # the epoch of the window that came late refits the model: every epoch analysed anew
    r = client.post(f"{url}/epochs", json=_json(epochs[late]))
    assert r.status_code == 201, r.text
    assert r.json()["alerts"] == []
    info = client.get(url).json()
    assert info["reference"]["fitted_epoch"] == pytest.approx(epochs[late].epoch, abs=1e-5)
    assert info["epochs"] == len(epochs)
    again = client.get(f"{url}/timeseries", params={"station": "S00"}).json()["points"]
    assert len(again) == len(with_s00)
    assert {p["state"] for p in again if p["epoch"] <= 2021.49589} == {"training"}
    assert client.get(f"{url}/status").json()["latest_epoch"] == pytest.approx(epochs[-1].epoch)


def test_reference_requests_that_cannot_work_are_refused(client) -> None:
    base = {"name": "x", "thresholds": LEVELS}
    for reference, fragment in [
        ({"model": "trajectory"}, "needs a training window"),
        ({"model": "epoch", "training": TRAINING}, "has no training window"),
        ({"model": "mean", "training": TRAINING, "dataset": "abc"}, "no dataset"),
        ({"model": "trajectory", "training": {"start": "2021-01-01", "end": "2020-01-01"}}, "start < end"),
        ({"model": "velocities"}, "model"),
    ]:  # fmt: skip
        assert_problem(
            client.post("/v1/networks", json={**base, "reference": reference}), 422, fragment
        )
    bad = {**base, "persistence": {"epochs": 4, "of": 3}}
    assert_problem(client.post("/v1/networks", json=bad), 422, "at most")
