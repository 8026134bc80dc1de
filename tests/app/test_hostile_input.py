"""Input an attacker would send (issue 22): it is stored as given or refused with a
problem document naming it, never turned into something else (both databases)."""

from __future__ import annotations

import pytest

from tests.app.conftest import assert_problem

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
