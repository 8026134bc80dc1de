"""``geodesy monitor`` (app/cli.py) end to end, on both databases: the simulated slope
(tests/app/slope.py) as CSV files, through the console entry point, on the store the service
reads."""

from __future__ import annotations

import json
import re
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from app.cli import parser
from geodesy.cli import main
from geodesy.io import read_stations, write_station_csv
from geodesy.options import AnalysisOptions, option_fields
from tests.app.conftest import DATA, make_client
from tests.app.slope import CREEP, DAYS, JUMP, T0, write_station_files
from tests.sinex_text import sinex_text

ROOT = Path(__file__).resolve().parents[2]


def test_monitor_commands_on_the_service_store(
    tmp_path: Path, database_url: str | None, epochs, capsys, chromium: str
) -> None:
    var = tmp_path / "var"
    store = ["--data-dir", str(var), *(["--database-url", database_url] if database_url else [])]
    levels = ["--warning-mm", "10,20", "--alarm-mm", "20,40"]
    init = ["monitor", "init", "slope", "--alpha", "1e-4", *levels, *store]
    assert main(init) == 0
    out = capsys.readouterr().out
    assert "reference: the first epoch ingested; persistence 3 of 5 epochs" in out
    assert main(init) == 2
    assert "a network named 'slope' exists" in capsys.readouterr().err

    files = [str(p) for p in write_station_files(epochs, tmp_path / "epochs")]
    bad = tmp_path / "epochs" / "bad.csv"
    bad.write_text("station,x_m,y_m,z_m\nA,1,2\n")
    assert main(["monitor", "ingest", "slope", *files[:30], str(bad), *files[30:], *store]) == 3
    err = capsys.readouterr().err
    assert re.search(r"bad\.csv, line 1: missing column", err), err
    assert "bad.csv: bad.csv" not in err  # the file named once
    assert f"{DAYS} epochs ingested, 0 already there, 1 failed" in err
    assert f"{CREEP}: ok -> " in err and f"{JUMP}: ok -> alarm" in err  # the alerts
    assert main(["monitor", "ingest", "slope", *files[:3], *store]) == 0  # a re-run skips
    assert "0 epochs ingested, 3 already there, 0 failed" in capsys.readouterr().err

    assert main(["monitor", "status", "slope", "--json", *store]) == 0
    status = json.loads(capsys.readouterr().out)
    states = {s["id"]: s["state"] for s in status["stations"]}
    assert states.pop(CREEP) == "alarm" and states.pop(JUMP) == "alarm"
    assert set(states.values()) == {"ok"}
    assert main(["monitor", "status", "slope", *store]) == 0
    table = capsys.readouterr().out
    assert re.search(rf"^{JUMP} +alarm +{T0 + (DAYS - 1) / 365.25:.4f}", table, re.M), table

    # the service reads the same store: the same network and the same status document
    with make_client(tmp_path, database_url=database_url, load_samples=False) as client:
        (net,) = client.get("/v1/networks").json()
        assert net["name"] == "slope" and net["epochs"] == DAYS
        assert net["options"]["alpha"] == 1e-4
        assert net["thresholds"]["vertical_mm"] == {"warning": 20.0, "alarm": 40.0}
        assert client.get(f"/v1/networks/{net['id']}/status").json() == status
        n_datasets = len(client.get("/v1/datasets").json())
        assert n_datasets == DAYS  # the bad file left none

        # a reference that cannot be used leaves no dataset and no network
        no_epoch = replace(read_stations(DATA / "istanbul_1998-03.csv"), epochs=np.full(5, np.nan))
        write_station_csv(no_epoch, tmp_path / "e.csv")
        ref = ["monitor", "init", "other", "--reference", str(tmp_path / "e.csv"), *store]
        assert main(ref) == 3
        assert "gives no epoch" in capsys.readouterr().err
        assert len(client.get("/v1/datasets").json()) == n_datasets
        assert len(client.get("/v1/networks").json()) == 1

    assert main(["monitor", "status", "nope", *store]) == 2
    assert "no network named 'nope'" in capsys.readouterr().err

    report = tmp_path / "report.html"
    assert main(["monitor", "report", "slope", "-o", str(report), *store]) == 0
    page = report.read_text()
    assert page.count("<img") == 12 + 1  # every station's series, the parameters
    # the sentence names the components in the order of the columns under it
    assert "in local system (East, North, Up)" in page and "E/N/U [mm]" in page
    assert re.search(rf"<td>{JUMP}</td><td>alarm</td>", page)
    assert re.search(rf"<td>{JUMP}</td><td>2025\.\d+</td><td>ok</td><td>alarm</td>", page)
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        from screenshot_report import blank, render
    finally:
        sys.path.pop(0)
    png = tmp_path / "report.png"
    assert render(report, png, height=1600) == "ok: 13 images"
    assert not blank(png)


def test_ingesting_only_bad_files_into_a_new_network_reports_each(tmp_path: Path, capsys) -> None:
    """No file becomes the reference: each is reported with its line, exit 3, no reference."""
    store = ["--data-dir", str(tmp_path / "var")]
    assert main(["monitor", "init", "empty", *store]) == 0
    bad = [tmp_path / "a.csv", tmp_path / "b.csv"]
    for path in bad:
        path.write_text("station,x_m\nA,1\n")
    assert main(["monitor", "ingest", "empty", *map(str, bad), *store]) == 3
    err = capsys.readouterr().err
    assert "a.csv, line 1: missing column" in err and "b.csv, line 1: missing column" in err
    assert "0 epochs ingested, 0 already there, 2 failed" in err
    # a missing file by name and reason, an unknown one named once and with its flag
    odd = tmp_path / "README.md"
    odd.write_text("nothing a reader knows\n")
    assert main(["monitor", "ingest", "empty", str(tmp_path / "nope.csv"), str(odd), *store]) == 3
    err = capsys.readouterr().err
    assert f"{tmp_path / 'nope.csv'}: No such file or directory" in err and "Errno" not in err
    assert err.count("README.md") == 1 and "(--format)" in err
    assert main(["monitor", "status", "empty", "--json", *store]) == 0
    status = json.loads(capsys.readouterr().out)
    assert status["reference_epoch"] is None and status["stations"] == []


def test_monitor_init_has_every_analysis_option() -> None:
    sub = next(a for a in parser()._actions if a.dest == "command")
    actions = {a.dest: a for a in sub.choices["init"]._actions}
    for f in option_fields(AnalysisOptions):
        assert actions[f.name].default == f.default, f.name


@pytest.mark.parametrize("argv", [["--help"], ["init", "--help"]])
def test_monitor_help(argv: list[str], capsys) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(["monitor", *argv])
    assert exit_.value.code == 0
    assert "geodesy monitor" in capsys.readouterr().out


def test_monitor_reference_webhook_epoch_and_format_flags(
    tmp_path: Path, database_url: str | None, capsys, monkeypatch
) -> None:
    """--reference, --webhook-url, --epoch and --format change what they say."""
    monkeypatch.setenv("GEODESY_WEBHOOK_ALLOW_NETWORKS", "127.0.0.1/32")  # the hook: loopback
    store = [
        "--data-dir",
        str(tmp_path / "var"),
        *(["--database-url", database_url] if database_url else []),
    ]
    ref = ["--reference", str(DATA / "sinex" / "istanbul_1997-10.snx")]
    hook = ["--webhook-url", "http://127.0.0.1:9/hook"]
    # two epochs: each decides (1 of 1), else no alert could come
    once = ["--persistence", "1/1"]
    assert main(["monitor", "init", "ist", *ref, *hook, *once, "--alpha", "0.01", *store]) == 0
    said = capsys.readouterr().out
    assert "reference: the epoch 1997.78630; persistence 1 of 1 epochs" in said
    assert re.search(r"webhook secret [0-9a-f]{64} \(shown once", said), said
    # a CSV without epochs: --epoch gives it; --format names the reader
    no_epoch = replace(read_stations(DATA / "istanbul_1998-03.csv"), epochs=np.full(5, np.nan))
    path = tmp_path / "march.txt"
    write_station_csv(no_epoch, path)
    assert main(["monitor", "ingest", "ist", str(path), *store]) == 3  # no epoch, no format
    assert main(["monitor", "ingest", "ist", str(path), "--format", "csv", *store]) == 3
    assert "gives no epoch" in capsys.readouterr().err
    argv = ["monitor", "ingest", "ist", str(path), "--format", "csv", "--epoch", "1998.2"]
    assert main([*argv, *store]) == 0
    assert "1 epoch ingested" in capsys.readouterr().err
    quick = {
        "webhook_attempts": 1,
        "webhook_backoff_s": 0.01,
        "webhook_allow_networks": "127.0.0.1/32",
    }
    with make_client(tmp_path, database_url=database_url, load_samples=False, **quick) as client:
        (net,) = client.get("/v1/networks").json()
        assert net["webhook_url"] == "http://127.0.0.1:9/hook"
        assert net["reference_epoch"] == pytest.approx(1997.786, abs=1e-3)
        assert net["epochs"] == 2
        alerts = client.get(f"/v1/networks/{net['id']}/alerts").json()
        assert {a["delivery"] for a in alerts} <= {"pending", "failed"} and alerts
        status = client.get(f"/v1/networks/{net['id']}/status").json()
        assert status["latest_epoch"] == pytest.approx(1998.2)


def test_monitor_init_reference_model_flags(tmp_path: Path, capsys) -> None:
    """Each reference model takes its own flags; a wrong one is a clear usage error."""
    store = ["--data-dir", str(tmp_path / "var")]
    for argv, fragment in [
        (["--reference-model", "trajectory"], "needs --training START/END"),
        (["--reference-model", "epoch", "--training", "2020-01-01/2021-01-01"], "takes no --training"),
        (["--reference-model", "velocities"], "needs --velocities FILE"),
        (["--reference-model", "mean", "--training", "2020-01-01/2021-01-01", "--reference", "x"], "takes no --reference"),
        (["--reference-model", "epoch", "--refit-every-days", "365"], "takes no --refit-every-days"),
    ]:  # fmt: skip
        assert main(["monitor", "init", "n", *argv, *store]) == 3
        assert fragment in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_:  # argparse: a usage error
        main(["monitor", "init", "n", "--persistence", "3", *store])
    assert exit_.value.code == 2 and "expected K/M" in capsys.readouterr().err
    ids = ["AAAA", "BBBB", "CCCC"]
    xyz = np.array([[4e6, 1e6, 4.8e6], [4.01e6, 1.0e6, 4.79e6], [4.0e6, 1.01e6, 4.8e6]])
    text = sinex_text(ids, xyz, 1e-6 * np.eye(18), velocities=np.full((3, 3), 0.01))
    path = tmp_path / "vel.snx"
    path.write_text(text)
    argv = ["monitor", "init", "v", "--reference-model", "velocities", "--velocities", str(path)]
    assert main([*argv, *store]) == 0
    assert f"reference: the positions and velocities of {path}" in capsys.readouterr().out
    argv = ["monitor", "init", "t", "--reference-model", "trajectory", "--training", "2020.0/2022"]
    assert main([*argv, "--noise", "white", *store]) == 0
    assert "trajectory of each station, fitted on 2020.0000-2022.0000" in capsys.readouterr().out
    argv = ["monitor", "init", "r", "--reference-model", "mean", "--training", "2020.0/2022"]
    assert main([*argv, "--refit-every-days", "182.5", *store]) == 0
    assert (
        "fitted on 2020.0000-2022.0000 when the first epoch after it arrives, then again "
        "every 182.5 days" in capsys.readouterr().out
    )
    assert main(["monitor", "init", "r0", *argv[3:], "--refit-every-days", "0.5", *store]) == 3
    assert "refit_every_days" in capsys.readouterr().err
