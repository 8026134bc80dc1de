"""POST /v1/triangulations and `geodesy triangulate`: stereo points that feed the similarity."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from geodesy.cli import main
from geodesy.io import read_stations
from tests.app.conftest import assert_problem, make_client
from tests.geodesy.photogrammetry.scenes import DISTANCE, NORMAL, scene


def _cameras_json(cam1, cam2) -> dict:
    return {
        k: {"rotation": c.rotation.tolist(), "centre": c.centre.tolist(), "focal_px": c.focal_px}
        for k, c in (("camera1", cam1), ("camera2", cam2))
    }


def test_endpoint(tmp_path: Path) -> None:
    cam1, cam2, X = scene()
    p1, p2 = cam1.project(X), cam2.project(X)
    body = {
        **_cameras_json(cam1, cam2),
        "points": [
            {"id": f"G{k}", "p1": p1[k].tolist(), "p2": p2[k].tolist()} for k in range(len(X))
        ],
    }
    with make_client(tmp_path) as c:
        for extra, mode in (
            ({}, "general"),
            ({"plane": {"normal": NORMAL.tolist(), "distance": DISTANCE}}, "planar (known plane)"),
            ({"estimate_plane": True}, "planar (estimated homography)"),
        ):
            r = c.post("/v1/triangulations", json={**body, **extra})
            assert r.status_code == 200, r.text
            out = r.json()
            assert out["mode"] == mode
            np.testing.assert_allclose([p["xyz"] for p in out["points"]], X, atol=1e-9)
        bad = {
            **body,
            "camera1": {**body["camera1"], "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 2]]},
        }
        assert_problem(c.post("/v1/triangulations", json=bad), 422, "rotation matrix")
        both = {
            **body,
            "estimate_plane": True,
            "plane": {"normal": NORMAL.tolist(), "distance": DISTANCE},
        }
        assert_problem(c.post("/v1/triangulations", json=both), 422, "not both")
        lone = {**body, "plane_sigma": 1e-3}
        assert_problem(c.post("/v1/triangulations", json=lone), 422, "plane_sigma needs a plane")
        widened = {**body, "estimate_plane": True, "plane_sigma": 1e-3}
        r = c.post("/v1/triangulations", json=widened)
        assert r.status_code == 200, r.text
        cov = np.array([p["cov"] for p in r.json()["points"]])
        assert np.allclose(np.linalg.eigvalsh(cov)[:, 0], 1e-6, rtol=1e-6)
        Xb = X + np.array([0.0, 0.0, -20.0])  # behind both cameras
        b1, b2 = cam1.project(Xb), cam2.project(Xb)
        behind = {
            **body,
            "points": [
                {"id": f"B{k}", "p1": b1[k].tolist(), "p2": b2[k].tolist()} for k in range(3)
            ],
        }
        assert_problem(c.post("/v1/triangulations", json=behind), 422, "behind a camera")


def test_cli_writes_stations_that_the_estimator_reads(tmp_path: Path) -> None:
    cam1, cam2, X = scene()
    rng = np.random.default_rng(5)
    p1 = cam1.project(X) + rng.normal(scale=0.5, size=(len(X), 2))
    p2 = cam2.project(X) + rng.normal(scale=0.5, size=(len(X), 2))
    corr = tmp_path / "corr.csv"
    pd.DataFrame(
        {
            "id": [f"G{k:03d}" for k in range(len(X))],
            "x1_px": p1[:, 0],
            "y1_px": p1[:, 1],
            "x2_px": p2[:, 0],
            "y2_px": p2[:, 1],
        }
    ).to_csv(corr, index=False)
    cams = tmp_path / "cams.json"
    cams.write_text(json.dumps(_cameras_json(cam1, cam2)))
    out = tmp_path / "points.csv"
    plane = ",".join(str(v) for v in (*NORMAL, DISTANCE))
    assert (
        main(
            [
                "triangulate",
                str(corr),
                str(cams),
                "-o",
                str(out),
                f"--plane={plane}",
                "--sigma-px",
                "0.5",
            ]
        )
        == 0
    )
    s = read_stations(out)
    assert len(s) == len(X) and np.abs(s.xyz @ NORMAL - DISTANCE).max() < 1e-9
    # planar points have no error across the plane (rank-2 covariance): general ones feed the estimator
    assert np.allclose(np.linalg.eigvalsh(s.cov)[:, 0], 0.0, atol=1e-12)
    args = ["triangulate", str(corr), str(cams), "-o", str(out)]
    assert main([*args, f"--plane={plane}", "--plane-sigma", "0.001"]) == 0
    assert np.allclose(np.linalg.eigvalsh(read_stations(out).cov)[:, 0], 1e-6, rtol=1e-6)
    assert main(["estimate", str(out), str(out), "--json"]) == 0  # regular once widened
    assert main([*args, "--plane-sigma", "0.001"]) == 2  # needs a plane
    with pytest.raises(SystemExit):
        main([*args, "--plane-sigma", "-1"])
    general = tmp_path / "general.csv"
    assert main(["triangulate", str(corr), str(cams), "-o", str(general)]) == 0
    assert main(["estimate", str(general), str(general), "--json"]) == 0  # the same epoch twice
    assert main(["triangulate", str(corr), str(tmp_path / "missing.json"), "-o", str(out)]) == 3


def test_stereo_example_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """data/stereo: triangulate both epochs, then the deformation analysis finds W34."""
    data = Path(__file__).resolve().parents[3] / "data" / "stereo"
    for epoch in (1, 2):
        args = [str(data / f"targets_epoch{epoch}.csv"), str(data / "cameras.json")]
        out = ["-o", str(tmp_path / f"wall{epoch}.csv"), "--sigma-px", "0.3"]
        assert main(["triangulate", *args, *out]) == 0
    capsys.readouterr()
    assert main(["analyze", str(tmp_path / "wall1.csv"), str(tmp_path / "wall2.csv")]) == 0
    page = capsys.readouterr().out
    assert "RESIDUALS IN THE INPUT AXES (X, Y, Z)" in page  # a local frame, not geocentric
    assert "moved stations:  W34\n" in page
    w34 = next(line for line in page.splitlines() if " W34 " in line).split()
    assert 30.0 < float(w34[3]) < 50.0  # 40 mm along the wall (x), sigma about 3 mm
    for suffix in ("md", "html"):  # the other reports name the same axes
        report = tmp_path / f"wall.{suffix}"
        assert (
            main(
                [
                    "report",
                    str(tmp_path / "wall1.csv"),
                    str(tmp_path / "wall2.csv"),
                    "-o",
                    str(report),
                ]
            )
            == 0
        )
        text = report.read_text()
        assert "x [mm]" in text and "y [mm]" in text and "z [mm]" in text
        assert "N [mm]" not in text and "E [mm]" not in text
        assert "in the input axes (x, y, z)" in text and "Cartesian metres" in text
    with make_client(tmp_path / "service") as c:  # no longitude/latitude for a map
        ids = []
        for epoch in (1, 2):
            path = tmp_path / f"wall{epoch}.csv"
            files = [("files", (path.name, path.read_bytes()))]
            ids.append(c.post("/v1/datasets", files=files, data={"name": path.stem}).json()["id"])
        r = c.get(f"/v1/datasets/{ids[0]}/stations", params={"format": "geojson"})
        assert_problem(r, 422, "local Cartesian frame")
        body = {"source": {"dataset": ids[0]}, "target": {"dataset": ids[1]}}
        out = c.post("/v1/analyses", json=body).json()
        assert out["result"]["axes"] == "xyz" and out["result"]["moved_ids"] == ["W34"]
        assert out["result"]["axis_labels"] == ["x", "y", "z"]
        r = c.get(f"/v1/analyses/{out['id']}/displacements.geojson")
        assert_problem(r, 422, "local Cartesian frame")
