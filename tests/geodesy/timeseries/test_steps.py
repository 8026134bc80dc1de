"""Step lists in NGL's steps.txt layout: reading, errors, and the CLI taking each
station's own steps."""

from __future__ import annotations

import csv
import datetime as dt
from pathlib import Path

import pytest

from geodesy import StationFileError
from geodesy.cli import main
from geodesy.timeseries import fit_trajectory, read_series, read_steps, station_steps

DATA = Path(__file__).resolve().parents[3] / "data" / "timeseries"
MXTM = str(DATA / "MXTM.NA.tenv3")

# the layout of steps_readme.txt (written here, not copied from NGL's file)
STEPS = """\
# a comment
MXTM  17SEP19  2  501.1872  120.50  7.1  us2000ar20
P156  05DEC22  1  AOAD/M_T  SCIS
P156  05DEC22  2  50.1187  12.0  5.0  nc12345678

mxtm  98JAN05  1  ASH700936D_M  NONE
"""


def test_read_and_select(tmp_path: Path) -> None:
    path = tmp_path / "steps.txt"
    path.write_text(STEPS)
    entries = read_steps(path)
    assert [(e.station, e.date, e.kind, e.line) for e in entries] == [
        ("MXTM", dt.date(2017, 9, 19), "earthquake", 2),
        ("P156", dt.date(2005, 12, 22), "equipment", 3),
        ("P156", dt.date(2005, 12, 22), "earthquake", 4),
        ("MXTM", dt.date(1998, 1, 5), "equipment", 6),
    ]
    assert entries[0].detail == "M7.1 at 120.5 km (us2000ar20)"
    assert entries[1].detail == "AOAD/M_T SCIS"
    assert station_steps(entries, "p156") == (dt.date(2005, 12, 22),)  # one date, two causes
    assert station_steps(entries, "MXTM") == (dt.date(1998, 1, 5), dt.date(2017, 9, 19))
    assert station_steps(entries, "LHAS") == ()


@pytest.mark.parametrize(
    ("line", "where"),
    [
        ("MXTM  17SEP19", "line 1, field 'code'"),
        ("MXTM  2017-09-19  1  X", "line 1, field 'date'"),
        ("MXTM  17SEP19  3  X", "line 1, field 'code'"),
        ("MXTM  17SEP19  2  501.1  120.5", "line 1, field 'magnitude'"),
        ("MXTM  17SEP19  2  501.1  far  7.1  us2000ar20", "line 1, field 'distance_km'"),
    ],
)
def test_errors_name_line_and_field(tmp_path: Path, line: str, where: str) -> None:
    path = tmp_path / "steps.txt"
    path.write_text(line + "\n")
    with pytest.raises(StationFileError, match=where):
        read_steps(path)


def test_the_cli_takes_each_stations_steps(tmp_path: Path, capsys) -> None:
    """A step list gives MXTM its own step (the fit equals that of --steps 2017-09-19; its
    1998 entry, before the series, is dropped with a note) and P156 none of MXTM's."""
    path = tmp_path / "steps.txt"
    path.write_text(STEPS)
    args = ["series", "fit", MXTM, "--noise", "white"]
    assert main([*args, "--steps", "2017-09-19"]) == 0
    by_date = capsys.readouterr().out
    assert main([*args, "--steps", str(path)]) == 0
    captured = capsys.readouterr()
    assert captured.out == by_date and "step 2017.7151 [mm]" in by_date
    assert "MXTM: 1 of its 2 steps" in captured.err and "not fitted" in captured.err
    out = tmp_path / "v.csv"
    p156 = str(DATA / "P156.pbo.final_igs08.pos")
    velocity = ["series", "velocity", MXTM, p156, "--noise", "white", "-o", str(out)]
    assert main([*velocity, "--steps", str(path)]) == 0
    rows = {(r["station"], r["method"]): r for r in csv.DictReader(out.open())}
    mxtm = fit_trajectory(read_series(MXTM), noise="white", steps=["2017-09-19"])
    p156_fit = fit_trajectory(read_series(p156), noise="white")  # 05DEC22: before P156's series
    assert float(rows["MXTM", "white"]["ve_mm_per_yr"]) == pytest.approx(
        mxtm.velocity_mm_per_yr[0], rel=1e-12
    )
    assert float(rows["P156", "white"]["ve_mm_per_yr"]) == pytest.approx(
        p156_fit.velocity_mm_per_yr[0], rel=1e-12
    )
