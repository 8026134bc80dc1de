"""The real SINEX pair (data/sinex/) through the CLI, the service and a monitoring network:
one answer, to the last bit, equal to the library's."""

from __future__ import annotations

import re

import numpy as np

from experiments.sinex_pair import FROM, TO, pair
from geodesy import AnalysisOptions
from geodesy.cli import main

LEVELS = {
    "horizontal_mm": {"warning": 10.0, "alarm": 30.0},
    "vertical_mm": {"warning": 20.0, "alarm": 60.0},
}
ROW = re.compile(r"^\s+\d+ (\w{4}) +([M* ]*?) +(-?\d+\.\d\d) +(-?\d+\.\d\d) +(-?\d+\.\d\d) ")


def _rows(text: str) -> dict[str, tuple[float, float, float]]:
    """Station -> (N, E, U) mm of the CLI's residual table."""
    return {
        m.group(1): (float(m.group(3)), float(m.group(4)), float(m.group(5)))
        for line in text.splitlines()
        if (m := ROW.match(line))
    }


def test_cli_prints_the_library_numbers(capsys) -> None:
    for constraints, covariance, code in (("keep", "full", 4), ("remove", "blocks", 0)):
        lib = pair(constraints).analyze(AnalysisOptions(covariance=covariance))
        argv = ["analyze", str(FROM), str(TO), "--constraints", constraints]
        assert main([*argv, "--covariance", covariance]) == code  # 4: undecidable
        out = capsys.readouterr().out
        g = lib.global_test
        assert f"{g.distribution} = {g.statistic:.4f}, critical value {g.critical_value:.4f}" in out
        assert f"moved stations:  {', '.join(lib.moved_ids)}" in out
        rows = _rows(out)
        assert list(rows) == [s.id for s in lib.stations]
        for s in lib.stations:
            e, n, u = s.displacement_enu_m * 1e3
            assert rows[s.id] == (round(n, 2), round(e, 2), round(u, 2)), s.id


def test_report_service_and_monitoring_agree(client, tmp_path) -> None:
    lib = pair("keep").analyze(AnalysisOptions())
    report = tmp_path / "pair.md"
    assert main(["report", str(FROM), str(TO), "-o", str(report)]) == 0
    text = report.read_text()
    assert f"| moved stations | {', '.join(lib.moved_ids)} |" in text
    assert f"chi2(2) = {lib.global_test.statistic:.4f}" in text

    uploaded = {}
    for path in (FROM, TO):
        r = client.post("/v1/datasets", files=[("files", (path.name, path.read_bytes()))])
        assert r.status_code == 201, r.text
        uploaded[path.name] = r.json()["id"]
    body = {
        "source": {"dataset": uploaded[FROM.name]},
        "target": {"dataset": uploaded[TO.name]},
    }
    r = client.post("/v1/analyses", json=body)
    assert r.status_code == 201, r.text
    res = r.json()["result"]
    assert res["covariance_model"] == "full"
    assert res["global_test"]["statistic"] == lib.global_test.statistic
    assert res["parameters"] == lib.similarity.parameters.tolist()
    assert res["sigmas"] == lib.similarity.sigmas.tolist()
    assert res["moved_ids"] == list(lib.moved_ids) and res["decided"] is lib.decided
    assert [s["statistic"] for s in res["stations"]] == [s.statistic for s in lib.stations]
    assert [s["displacement_enu_m"] for s in res["stations"]] == [
        s.displacement_enu_m.tolist() for s in lib.stations
    ]

    r = client.post(
        "/v1/networks",
        json={
            "name": "euref-1996",
            "reference": {"dataset": uploaded[FROM.name]},
            "thresholds": LEVELS,
            "persistence": {"epochs": 1, "of": 1},  # two epochs: the second decides
        },
    )
    assert r.status_code == 201, r.text
    net = r.json()["id"]
    r = client.post(f"/v1/networks/{net}/epochs", files=[("files", (TO.name, TO.read_bytes()))])
    assert r.status_code == 201, r.text
    epoch = r.json()
    analysis = epoch["analysis"]
    assert analysis["global_test"]["statistic"] == lib.global_test.statistic
    assert analysis["parameters"] == lib.similarity.parameters.tolist()
    assert analysis["moved_ids"] == list(lib.moved_ids)
    by_station = {a["station"]: a["displacement_enu_mm"] for a in epoch["alerts"]}
    for s in lib.stations:
        if s.id in by_station:
            np.testing.assert_array_equal(by_station[s.id], s.displacement_enu_m * 1e3)
    assert set(by_station) == {s.id for s in lib.stations}  # every station changed state
