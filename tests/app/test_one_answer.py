"""One answer per question (issue 23): the seed's Istanbul pair with default options gives
the same similarity from `geodesy estimate --json` and `POST /v1/similarity` (all five
stations, the seed's Table 4), and the same analysis from `geodesy analyze --json` and
`POST /v1/analyses` (stable-point detection); networks default to `monitor init`'s levels."""

from __future__ import annotations

import json

from geodesy.cli import main
from geodesy.monitoring import DEFAULT_THRESHOLDS
from tests.app.conftest import DATA, epoch_json

FROM, TO = DATA / "istanbul_1997-10.csv", DATA / "istanbul_1998-03.csv"


def _cli(capsys, *args: str) -> dict:
    main([*args, str(FROM), str(TO), "--json"])
    return json.loads(capsys.readouterr().out)


def test_estimate_is_similarity_and_analyze_is_analyses(client, datasets, capsys) -> None:
    estimate = _cli(capsys, "estimate")
    similarity = client.post(
        "/v1/similarity", json={"source": epoch_json(FROM), "target": epoch_json(TO)}
    ).json()
    assert similarity["detection"] == "none" and similarity["stable_ids"] == [
        s["id"] for s in similarity["stations"]
    ]
    shared = set(estimate) - {"stations"}
    assert {k: similarity[k] for k in shared} == {k: estimate[k] for k in shared}
    # the seed's Table 4 (seed 001): the translation of all five stations, metres
    assert [round(t, 2) for t in similarity["translation"]] == [-274.67, 100.23, 140.79]

    analyze = _cli(capsys, "analyze")
    body = {
        "source": {"dataset": datasets["istanbul_1997-10.csv"]},
        "target": {"dataset": datasets["istanbul_1998-03.csv"]},
    }
    analyses = client.post("/v1/analyses", json=body).json()["result"]
    assert analyses.pop("notes") == []
    assert analyses == analyze
    assert analyze["detection"] == "exclusion" and analyze["stable_ids"] != similarity["stable_ids"]


def test_a_network_without_levels_takes_those_of_monitor_init(client) -> None:
    r = client.post("/v1/networks", json={"name": "defaults"})
    assert r.status_code == 201, r.text
    levels = r.json()["thresholds"]
    assert levels == {
        "horizontal_mm": {
            "warning": DEFAULT_THRESHOLDS.horizontal_warning_mm,
            "alarm": DEFAULT_THRESHOLDS.horizontal_alarm_mm,
        },
        "vertical_mm": {
            "warning": DEFAULT_THRESHOLDS.vertical_warning_mm,
            "alarm": DEFAULT_THRESHOLDS.vertical_alarm_mm,
        },
    }
