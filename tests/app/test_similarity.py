"""POST /v1/similarity."""

from __future__ import annotations

import numpy as np

from geodesy import analyze_deformation, estimate_similarity
from geodesy.io import read_stations
from tests.app.conftest import DATA, assert_problem, epoch_json

E1, E2 = DATA / "istanbul_1997-10.csv", DATA / "istanbul_1998-03.csv"


def test_istanbul_equals_the_library_to_the_last_digit(client) -> None:
    r = client.post(
        "/v1/similarity",
        json={"source": epoch_json(E1), "target": epoch_json(E2), "detection": "none"},
    )
    assert r.status_code == 200, r.text
    body = r.json()
    a, b = read_stations(E1), read_stations(E2)
    lib = estimate_similarity(a.xyz, b.xyz, a.cov, b.cov)
    assert body["translation"] == lib.translation.tolist()
    assert body["scale"] == lib.scale and body["cost"] == lib.cost
    assert body["covariance"] == lib.covariance.tolist()
    assert body["rotation_axis"] == lib.rotation_axis.tolist()
    assert body["rotation_angle_deg"] == lib.rotation_angle_deg
    assert body["cost_trace"] == list(lib.cost_trace)
    assert body["proj_pipeline"] == lib.to_proj_pipeline()
    assert body["parameter_names"][0] == "tx_m" and body["dof"] == 8
    rec = analyze_deformation(a.xyz, b.xyz, a.cov, b.cov, ids=a.ids, detection="none").station(
        "IST2"
    )
    out = next(s for s in body["stations"] if s["id"] == "IST2")
    assert out["displacement_enu_m"] == rec.displacement_enu_m.tolist()
    assert out["p_value"] == rec.p_value


def test_sigma_and_correlation_stations_and_options(client) -> None:
    src, tgt = epoch_json(E1), epoch_json(E2)
    for st in src["stations"]:
        cov = np.array(st.pop("cov"))
        sd = np.sqrt(np.diag(cov))
        st["sigma"] = sd.tolist()
        st["corr"] = [
            cov[0, 1] / sd[0] / sd[1],
            cov[0, 2] / sd[0] / sd[2],
            cov[1, 2] / sd[1] / sd[2],
        ]
    body = {
        "source": src,
        "target": tgt,
        "method": "gauss_newton",
        "model": "rigid",
        "uncertainty": "aposteriori",
        "detection": "exclusion",
    }
    r = client.post("/v1/similarity", json=body)
    assert r.status_code == 200, r.text
    out = r.json()
    assert out["model"] == "rigid" and out["scale"] == 1.0 and out["uncertainty"] == "aposteriori"
    a, b = read_stations(E1), read_stations(E2)
    lib = analyze_deformation(
        a.xyz, b.xyz, a.cov, b.cov, ids=a.ids, method="gauss_newton", model="rigid"
    )
    assert out["detection"] == "exclusion" and out["moved_ids"] == list(lib.moved_ids)
    assert out["axes"] == lib.axes == "enu"  # geocentric input: East, North, Up
    assert np.isclose(out["sigmas"][0] ** 2, out["covariance"][0][0])


def test_validation_errors_are_problem_documents(client) -> None:
    bad = {"source": {"stations": [{"id": "A", "xyz": [1, 2, 3]}]}, "target": epoch_json(E2)}
    body = assert_problem(client.post("/v1/similarity", json=bad), 422, "give either cov or sigma")
    assert body["errors"]
    assert_problem(
        client.post(
            "/v1/similarity", content=b"{not json", headers={"content-type": "application/json"}
        ),
        422,
    )


def test_library_errors_name_the_station(client) -> None:
    src, tgt = epoch_json(E1), epoch_json(E2)
    src["stations"][2]["cov"] = [[1e-6, 0, 0], [0, -1e-6, 0], [0, 0, 1e-6]]
    body = assert_problem(
        client.post("/v1/similarity", json={"source": src, "target": tgt}),
        422,
        "station 2 ('IST3')",
        "not positive semi-definite",
    )
    assert body["error"] == "CovarianceError"
    dup = epoch_json(E1)
    dup["stations"][1]["id"] = "IST1"
    body = assert_problem(
        client.post("/v1/similarity", json={"source": dup, "target": tgt}),
        422,
        "duplicate station id 'IST1'",
    )
    assert body["station"] == "IST1"
    few = {"source": {"stations": epoch_json(E1)["stations"][:2]}, "target": tgt}
    assert_problem(client.post("/v1/similarity", json=few), 422, "only 2 stations in common")


def test_request_and_station_limits(app_client) -> None:
    with app_client(max_request_mb=0.001, max_stations=4) as c:
        assert_problem(
            c.post("/v1/similarity", json={"source": epoch_json(E1), "target": epoch_json(E2)}),
            413,
            "exceeds the limit",
        )
    with app_client(max_stations=4) as c:
        assert_problem(
            c.post("/v1/similarity", json={"source": epoch_json(E1), "target": epoch_json(E2)}),
            422,
            "the limit is 4",
        )


def test_unknown_route_and_method(client) -> None:
    assert_problem(client.get("/v1/nothing"), 404)
    assert_problem(client.get("/v1/similarity"), 405)


def test_full_covariances_inline(client) -> None:
    """``full_cov`` (3n, 3n) per epoch: the library's full-covariance analysis, digit for digit;
    ``covariance="blocks"`` drops it; bad matrices are 422 naming the field or the station."""
    a, b = read_stations(E1), read_stations(E2)
    rng = np.random.default_rng(5)
    G = rng.normal(size=(15, 15)) / 4
    full = np.kron(np.eye(5), np.eye(3)) * 4e-6 + 1e-6 * G @ G.T  # correlated stations

    def body(cov, **extra):
        epochs = []
        for s in (a, b):
            e = epoch_json(E1 if s is a else E2)
            for st in e["stations"]:
                del st["cov"]
            epochs.append({**e, "full_cov": cov})
        return {"source": epochs[0], "target": epochs[1], "detection": "none", **extra}

    r = client.post("/v1/similarity", json=body(full.tolist()))
    assert r.status_code == 200, r.text
    out = r.json()
    lib = analyze_deformation(a.xyz, b.xyz, full, full, ids=a.ids, detection="none")
    assert out["covariance_model"] == "full"
    assert out["translation"] == lib.similarity.translation.tolist()
    assert out["cost"] == lib.similarity.cost
    p = {s["id"]: s["p_value"] for s in out["stations"]}
    assert p == {r.id: r.p_value for r in lib.stations}
    r = client.post("/v1/similarity", json=body(full.tolist(), covariance="blocks"))
    assert r.json()["covariance_model"] == "blocks"
    assert_problem(client.post("/v1/similarity", json=body(full[:12].tolist())), 422, "15 rows")
    asym = full.copy()
    asym[4, 10] += 1e-6
    assert_problem(
        client.post("/v1/similarity", json=body(asym.tolist())), 422, "station 1 ('IST2')"
    )
    both = body(full.tolist())
    both["source"]["stations"][0]["cov"] = a.cov[0].tolist()
    assert_problem(client.post("/v1/similarity", json=both), 422, "full_cov or per-station")
