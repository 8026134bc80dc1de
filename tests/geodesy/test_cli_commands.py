"""The report, batch, demo and serve commands, JSON output, station selection, exit codes."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import numpy as np
import pandas as pd
import pytest

from geodesy import estimate_similarity
from geodesy.cli import main
from geodesy.io import read_stations, write_station_csv
from geodesy.similarity import PARAMETER_NAMES
from geodesy.stations import StationSet

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "data"
E1, E2 = str(DATA / "istanbul_1997-10.csv"), str(DATA / "istanbul_1998-03.csv")


def test_estimate_json_has_the_service_fields(capsys) -> None:
    assert main(["estimate", E1, E2, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    a, b = read_stations(E1), read_stations(E2)
    lib = estimate_similarity(a.xyz, b.xyz, a.cov, b.cov)
    assert (
        out["translation"] == lib.translation.tolist()
        and out["covariance"] == lib.covariance.tolist()
    )
    assert out["proj_pipeline"] == lib.to_proj_pipeline() and out["stations"][0]["id"] == "IST1"


def test_include_exclude(capsys) -> None:
    assert main(["estimate", E1, E2, "--exclude", "IST2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["dof"] == 3 * 4 - 7
    assert (
        main(["estimate", E1, E2, "--include", "IST1,IST3,IST4,IST5", "--model", "rigid", "--json"])
        == 0
    )
    assert json.loads(capsys.readouterr().out)["dof"] == 3 * 4 - 6
    assert main(["estimate", E1, E2, "--include", "IST1,NOPE"]) == 3
    assert "not common to both files: ['NOPE']" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("suffix", "marker"), [(".html", "<!DOCTYPE html>"), (".md", "# Deformation")]
)
def test_report_files(tmp_path: Path, suffix: str, marker: str) -> None:
    out = tmp_path / f"report{suffix}"
    assert main(["report", E1, E2, "-o", str(out)]) == 0
    text = out.read_text()
    assert text.startswith(marker)
    assert "IST1" in text and "Molodensky-Badekas" in text
    if suffix == ".html":
        assert (
            text.count("data:image/png;base64,") == 4
        )  # plan, vertical, convergence, cancellation
        assert "http://" not in text and "https://" not in text.replace(
            "https://geodesy.invalid", ""
        )


def test_report_text_on_stdout(capsys) -> None:
    assert main(["report", E1, E2]) == 0
    assert "RESIDUALS IN LOCAL SYSTEM (NORTH, EAST, UP)" in capsys.readouterr().out


def test_demo_says_where_it_wrote(tmp_path: Path, capsys) -> None:
    out = tmp_path / "demo.html"
    assert main(["demo", "-o", str(out)]) == 0
    assert capsys.readouterr().out.strip() == str(out.resolve())
    assert out.stat().st_size > 50_000


def test_batch_of_60_epochs(tmp_path: Path, capsys) -> None:
    ref = read_stations(E1)
    rng = np.random.default_rng(9)
    files = []
    for k in range(60):
        L = np.linalg.cholesky(ref.cov)
        xyz = (
            ref.xyz
            + np.array([0.002, -0.001, 0.003]) * k / 10
            + np.einsum("nij,nj->ni", L, rng.standard_normal((5, 3)))
        )
        epochs = np.full(5, 1998.0 + k / 52)
        path = tmp_path / f"epoch{k:02d}.csv"
        write_station_csv(StationSet(ref.ids, xyz, ref.cov, epochs), path)
        files.append(str(path))
    bad = tmp_path / "broken.csv"
    bad.write_text("station,x_m\n")
    out, plot = tmp_path / "results.csv", tmp_path / "ts.png"
    assert main(["batch", E1, *files, str(bad), "-o", str(out), "--plot", str(plot)]) == 0
    err = capsys.readouterr().err
    # plain lines when not a TTY, one per chunk of epochs
    assert err.count("geodesy: batch ") == 2 and "batch 50/61" in err and "batch 61/61" in err
    table = pd.read_csv(out)
    assert len(table) == 61 and table["error"].notna().sum() == 1
    assert table["epoch_year"].iloc[0] == pytest.approx(1998.0)
    assert table["tx_m"].notna().sum() == 60 and plot.read_bytes()[:4] == b"\x89PNG"
    # one vectorised estimate of all epochs: the single estimate of each, to 1e-12
    for k in (0, 29, 59):
        one = estimate_similarity(ref.xyz, read_stations(files[k]).xyz, ref.cov, ref.cov)
        row = table.iloc[k]
        got = row[list(PARAMETER_NAMES)].to_numpy(dtype=float)
        assert np.all(np.abs(got - one.parameters) <= 1e-12 * (np.abs(one.parameters) + one.sigmas))
        assert row["variance_factor"] == pytest.approx(one.variance_factor, rel=1e-12)


def test_exit_codes(tmp_path: Path, capsys) -> None:
    with pytest.raises(SystemExit) as usage:
        main(["report"])
    assert usage.value.code == 2
    missing = tmp_path / "nope.csv"
    assert main(["estimate", E1, str(missing)]) == 3
    assert main(["estimate", E1, E2, "--tol", "0", "--max-iter", "1"]) == 4
    assert main(["analyze", E1, E2]) == 4  # undecidable
    assert main(["report", E1, E2, "-o", str(tmp_path / "no" / "dir" / "r.html")]) == 3
    capsys.readouterr()


def test_help_states_units_and_conventions() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "geodesy.cli", "estimate", "--help"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "position-vector convention" in proc.stdout and "m^2" in proc.stdout


@pytest.mark.slow
def test_serve_starts_the_service(tmp_path: Path) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = {**os.environ, "GEODESY_DATA_DIR": str(tmp_path / "var")}
    proc = subprocess.Popen(
        [sys.executable, "-m", "geodesy.cli", "serve", "--port", str(port)],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        for _ in range(200):
            try:
                assert httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=1).json() == {
                    "status": "ok"
                }
                break
            except httpx.HTTPError:
                time.sleep(0.1)
        else:
            raise AssertionError("geodesy serve did not answer")
    finally:
        proc.terminate()
        proc.wait(timeout=15)


def test_html_report_in_headless_chromium(tmp_path: Path, chromium: str) -> None:
    """Debian's chromium renders the report: images decode, no script error, non-blank screenshot."""
    png = tmp_path / "report.png"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "screenshot_report.py"), "--out", str(png)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr + proc.stdout
    assert "page check: ok: 4 images" in proc.stdout
