"""``geodesy series fit|velocity`` on real files: the library's numbers, JSON and CSV."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from geodesy.cli import main
from geodesy.timeseries import fit_trajectory, midas_velocity, read_series

DATA = Path(__file__).resolve().parents[3] / "data" / "timeseries"
MXTM = str(DATA / "MXTM.NA.tenv3")


def test_fit_text_and_json(capsys) -> None:
    assert main(["series", "fit", MXTM, "--noise", "flicker+white", "--steps", "2017-09-19"]) == 0
    text = capsys.readouterr().out
    s = read_series(MXTM)
    lib = fit_trajectory(s, noise="flicker+white", steps=["2017-09-19"])
    v, sd = lib.velocity_mm_per_yr, lib.velocity_sigma_mm_per_yr
    assert f"{v[2]:>9.2f} +-{sd[2]:>5.2f}" in text.splitlines()[3]
    assert "step 2017.7151 [mm]" in text and "MIDAS" in text
    assert main(["series", "fit", MXTM, "--noise", "white", "--periods", "1", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    lib = fit_trajectory(s, noise="white", periods_yr=(1.0,))
    assert doc["velocity_mm_per_yr"] == lib.velocity_mm_per_yr.tolist()
    assert doc["midas_velocity_mm_per_yr"] == midas_velocity(s).velocity_mm_per_yr.tolist()
    assert doc["components"][2]["component"] == "up" and doc["axes"] == ["east", "north", "up"]


def test_velocity_many_files(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.tenv"
    bad.write_text("nonsense\n")
    out = tmp_path / "v.csv"
    files = [MXTM, str(DATA / "P156.pbo.final_igs08.pos"), str(bad)]
    assert main(["series", "velocity", *files, "--noise", "white", "-o", str(out)]) == 3
    err = capsys.readouterr().err
    assert "bad.tenv" in err and "series velocity 3/3" in err
    rows = list(csv.DictReader(out.open()))
    assert [(r["station"], r["method"]) for r in rows] == [
        ("MXTM", "white"), ("MXTM", "midas"), ("P156", "white"), ("P156", "midas"),
    ]  # fmt: skip
    p156 = midas_velocity(read_series(DATA / "P156.pbo.final_igs08.pos"))
    assert np.isclose(float(rows[3]["ve_mm_per_yr"]), p156.velocity_mm_per_yr[0], rtol=1e-12)


def test_plot(tmp_path: Path) -> None:
    out = tmp_path / "mxtm.png"
    assert main(["series", "plot", MXTM, "--noise", "white", "-o", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000
