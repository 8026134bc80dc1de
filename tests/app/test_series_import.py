"""Station series into a network (POST /v1/networks/{id}/series, geodesy monitor import),
on both databases: real files of three formats give the status and alerts that ingesting
the per-day epoch files built from them gives; a bad file leaves nothing behind."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from geodesy.cli import main
from geodesy.epochs import decimal_year, to_datetime
from geodesy.frames import ecef2enu_matrix, ecef2geodetic
from geodesy.io import write_station_csv
from geodesy.stations import StationSet
from geodesy.timeseries import read_series
from tests.app.conftest import DATA, make_client

SERIES = DATA / "timeseries"
FILES = ("P156.pbo.final_igs08.pos", "P403.pbo.nam08.csv", "LHAS.tenv3")  # pos, gage, tenv3
SPAN = (2006.43, 2007.08)  # the three overlap here
LEVELS = {
    "horizontal_mm": {"warning": 10, "alarm": 20},
    "vertical_mm": {"warning": 30, "alarm": 60},
}


@pytest.fixture(scope="module")
def excerpts(tmp_path_factory) -> list[Path]:
    """The three real files cut to their common span: the header lines and the records
    inside it, byte for byte."""
    folder = tmp_path_factory.mktemp("series")
    out = []
    for name in FILES:
        s = read_series(SERIES / name)
        keep = set(s.lines[(s.epochs >= SPAN[0]) & (s.epochs <= SPAN[1])].tolist())
        records = set(s.lines.tolist())
        lines = (SERIES / name).read_bytes().splitlines(keepends=True)
        text = b"".join(line for k, line in enumerate(lines, 1) if k not in records or k in keep)
        (folder / name).write_bytes(text)
        out.append(folder / name)
    return out


def _day_files(paths: list[Path], folder: Path) -> list[Path]:
    """One station CSV a day built straight from the series records (not through the
    service's alignment): ECEF from each file's reference position, epoch at noon."""
    days: dict[int, list[tuple[str, np.ndarray, np.ndarray]]] = {}
    for path in paths:
        s = read_series(path)
        assert s.reference_xyz_m is not None
        lon, lat, _ = ecef2geodetic(s.reference_xyz_m[None])
        R = ecef2enu_matrix(lon, lat)[0]
        for t, enu, cov in zip(s.epochs, s.enu_m, s.cov_enu_m2, strict=True):
            day = to_datetime(float(t)).date().toordinal()
            days.setdefault(day, []).append(
                (s.station, s.reference_xyz_m + R.T @ enu, R.T @ cov @ R)
            )
    folder.mkdir()
    files = []
    for day, rows in sorted(days.items()):
        noon = decimal_year(to_datetime(2000.0).fromordinal(day).replace(hour=12))
        sset = StationSet(
            tuple(r[0] for r in rows),
            np.array([r[1] for r in rows]),
            np.array([r[2] for r in rows]),
            np.full(len(rows), noon),
        )
        files.append(folder / f"{day}.csv")
        write_station_csv(sset, files[-1])
    return files


def _network(client, name: str) -> str:
    # three stations a continent apart: a translation leaves their relative motion to see
    body = {"name": name, "thresholds": LEVELS, "options": {"alpha": 0.01, "model": "translation"}}
    r = client.post("/v1/networks", json=body)
    assert r.status_code == 201, r.text
    return f"/v1/networks/{r.json()['id']}"


def _upload(paths: list[Path]) -> list:
    return [("files", (p.name, p.read_bytes())) for p in paths]


def test_an_import_is_the_per_epoch_ingest_of_its_records(client, excerpts, tmp_path) -> None:
    imported = _network(client, "imported")
    r = client.post(f"{imported}/series", files=_upload(excerpts))
    assert r.status_code == 200, r.text
    out = r.json()
    assert [f["error"] for f in out["files"]] == [None, None, None]
    assert {f["station"] for f in out["files"]} == {"P156", "P403", "LHAS"}
    # a day that lacks a station (LHAS misses many) has 2: no similarity (need 3)
    assert out["ingested"] > 100 and out["ingested"] + len(out["failed"]) == out["epochs"]
    assert all("(need 3)" in f for f in out["failed"])

    by_epoch = _network(client, "by epoch")
    days = _day_files(excerpts, tmp_path / "days")
    # the reference epoch first: the first day of the most stations, as the import does
    sizes = [len(p.read_text().splitlines()) for p in days]
    days.insert(0, days.pop(sizes.index(max(sizes))))
    refused = 0
    for path in days:
        r = client.post(f"{by_epoch}/epochs", files=[("files", (path.name, path.read_bytes()))])
        assert r.status_code in (201, 422), (path.name, r.text)
        refused += r.status_code == 422
    assert refused == len(out["failed"])

    a, b = (client.get(f"{u}/status").json() for u in (imported, by_epoch))
    assert a["latest_epoch"] == pytest.approx(b["latest_epoch"], abs=1e-9)
    assert a["reference_epoch"] == pytest.approx(b["reference_epoch"], abs=1e-9)
    for sa, sb in zip(a["stations"], b["stations"], strict=True):
        assert (sa["id"], sa["state"]) == (sb["id"], sb["state"])
        np.testing.assert_allclose(sa["displacement_enu_mm"], sb["displacement_enu_mm"], atol=1e-6)
    alerts_a, alerts_b = (client.get(f"{u}/alerts").json() for u in (imported, by_epoch))
    assert alerts_a, "the stations move: the single-epoch reference alerts"
    assert [(x["station"], round(x["epoch"], 6), x["state"]) for x in alerts_a] == [
        (x["station"], round(x["epoch"], 6), x["state"]) for x in alerts_b
    ]
    # the same files again: every epoch is there already
    again = client.post(f"{imported}/series", files=_upload(excerpts)).json()
    assert again["ingested"] == 0 and again["skipped"] == out["ingested"]


def test_a_bad_file_leaves_the_network_as_it_was(client, excerpts, tmp_path) -> None:
    url = _network(client, "bad")
    lines = excerpts[1].read_text().splitlines(keepends=True)
    k = next(i for i, line in enumerate(lines) if line.startswith("2006-09-0"))
    lines[k] = lines[k].replace(",", ",x", 1)
    bad = tmp_path / "P403.pbo.nam08.csv"
    bad.write_text("".join(lines))
    n_datasets = len(client.get("/v1/datasets").json())
    out = client.post(f"{url}/series", files=_upload([bad])).json()
    (f,) = out["files"]
    assert (
        f["station"] is None
        and f"line {k + 1}" in f["error"]
        and "P403.pbo.nam08.csv" in f["error"]
    )
    assert out["epochs"] == out["ingested"] == 0
    assert client.get(url).json()["epochs"] == 0
    assert len(client.get("/v1/datasets").json()) == n_datasets
    # with the good ones the bad one is reported, the others go in (two stations: the
    # first epoch is the reference, the others cannot be analysed, and say so)
    out = client.post(f"{url}/series", files=_upload([excerpts[0], bad, excerpts[2]])).json()
    assert [f["error"] is None for f in out["files"]] == [True, False, True]
    assert out["files"][0]["records"] > 200 and out["ingested"] == 1
    assert all("in common between" in f and "(need 3)" in f for f in out["failed"])
    # displacements only: the error says what to give
    tenv = SERIES / "LHAS.tenv"
    fresh = _network(client, "tenv")
    out = client.post(f"{fresh}/series", files=_upload([tenv])).json()
    assert "displacements only" in out["files"][0]["error"]
    assert "--positions" in out["files"][0]["error"]


def test_monitor_import_and_alerts_on_the_command_line(
    tmp_path: Path, database_url: str | None, excerpts, capsys
) -> None:
    store = [
        "--data-dir",
        str(tmp_path / "var"),
        *(["--database-url", database_url] if database_url else []),
    ]
    levels = ["--warning-mm", "10,30", "--alarm-mm", "20,60"]
    init = ["monitor", "init", "three", "--alpha", "0.01", "--model", "translation", *levels]
    assert main([*init, *store]) == 0
    capsys.readouterr()
    # exit 3: the days of fewer than 3 stations cannot be analysed (listed on stderr)
    assert main(["monitor", "import", "three", *map(str, excerpts), "--json", *store]) == 3
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert out["align"] == "day" and out["ingested"] > 100
    assert f"3 of 3 files, {out['epochs']} epochs: {out['ingested']} ingested" in captured.err
    assert "import" in captured.err  # the progress bar
    assert main(["monitor", "alerts", "three", "--json", *store]) == 0
    alerts = json.loads(capsys.readouterr().out)
    assert len(alerts) == out["alerts"] > 0
    with make_client(tmp_path, database_url=database_url, load_samples=False) as client:
        (net,) = client.get("/v1/networks").json()
        served = client.get(f"/v1/networks/{net['id']}/alerts").json()
    assert served == alerts
    assert main(["monitor", "alerts", "three", *store]) == 0
    first = alerts[0]
    assert (
        f"{first['epoch']:.5f} {first['station']}: ok -> {first['state']} (since"
        in capsys.readouterr().out
    )
