"""Station series cut into network epochs (geodesy.monitoring.align_series), on the real
series files of data/timeseries."""

from __future__ import annotations

import datetime as dt

import numpy as np
import pytest

from geodesy.epochs import decimal_year, to_datetime
from geodesy.io import read_stations
from geodesy.monitoring import align_series
from geodesy.stations import StationSet
from geodesy.timeseries import read_series
from tests.app.conftest import DATA

SERIES = DATA / "timeseries"


def test_daily_records_become_one_epoch_a_day_at_noon() -> None:
    files = ["P156.pbo.final_igs08.pos", "P403.pbo.nam08.csv", "LHAS.tenv3"]
    series = [read_series(SERIES / f) for f in files]
    out = align_series(series)
    assert out.failed == {}
    assert out.stations == {s.station: len(s) for s in series}
    days = {to_datetime(float(s.epochs[0])).date() for s in series}
    every = set().union(*({to_datetime(float(t)).date() for t in s.epochs} for s in series))
    assert len(out.epochs) == len(every) and days <= every
    for sset in out.epochs[::97]:
        noon = to_datetime(sset.epoch or 0.0) + dt.timedelta(seconds=1)  # decimal-year digits
        assert (noon.hour, noon.minute) == (12, 0)
        assert np.all(sset.epochs == sset.epoch)
    # on a day of all three, P156's ECEF position is the .pos file's own XYZ columns
    # (the file gives both XYZ and NEU: an independent check)
    all3 = [e for e in out.epochs if len(e) == 3]
    assert len(all3) > 100
    sset = all3[50]
    xyz = _pos_xyz(SERIES / "P156.pbo.final_igs08.pos", f"{to_datetime(sset.epoch or 0):%Y%m%d}")
    np.testing.assert_allclose(sset.xyz[sset.ids.index("P156")], xyz, atol=2e-5)


def _pos_xyz(path, yyyymmdd: str) -> np.ndarray:
    for line in path.read_text().splitlines():
        if line.startswith(" " + yyyymmdd):
            return np.array([float(v) for v in line.split()[3:6]])
    raise AssertionError(yyyymmdd)


def test_a_station_absent_on_a_day_is_not_in_that_epoch() -> None:
    p156, p403 = (
        read_series(SERIES / f) for f in ("P156.pbo.final_igs08.pos", "P403.pbo.nam08.csv")
    )
    out = align_series([p156, p403])
    days = [{to_datetime(float(t)).date() for t in s.epochs} for s in (p156, p403)]
    both = [e for e in out.epochs if len(e) == 2]
    assert len(both) == len(days[0] & days[1]) > 100
    assert len(out.epochs) == len(days[0] | days[1])
    assert {e.ids for e in out.epochs} == {("P156",), ("P403",), ("P156", "P403")}


def test_displacements_only_need_positions() -> None:
    tenv = read_series(SERIES / "LHAS.tenv")
    out = align_series([tenv])
    assert out.epochs == [] and "displacements only" in out.failed[tenv.source]
    assert "--positions" in out.failed[tenv.source]
    xyz = read_series(SERIES / "LHAS.tenv3").reference_xyz_m
    assert xyz is not None
    positions = StationSet(("LHAS",), xyz[None], np.eye(3)[None] * 1e-6, np.array([np.nan]))
    out = align_series([tenv], positions=positions)
    assert out.failed == {} and len(out.epochs) == len(tenv)


def test_a_station_twice_or_two_records_in_an_epoch_leave_the_file_out() -> None:
    first, second = read_series(SERIES / "LHAS.tenv3"), read_series(SERIES / "LHAS.series")
    positions = read_stations(DATA / "istanbul_1997-10.csv")  # no LHAS: only the first goes
    out = align_series([first, second], positions=positions)
    assert list(out.failed) == [second.source]
    assert out.stations == {"LHAS": len(first)}
    # rule "day" with two records on one day: the line of the second is named
    t = np.array([decimal_year(dt.datetime(2020, 3, 1, h)) for h in (6, 18)])
    twice = read_series(SERIES / "P403.pbo.nam08.csv")
    twice = type(twice)(
        "TWO", t, twice.enu_m[:2], twice.cov_enu_m2[:2], twice.reference_xyz_m, source="two.csv"
    )
    out = align_series([twice])
    assert (
        "line 2: a second record of TWO in the epoch of 2020-03-01 18:00" in out.failed["two.csv"]
    )
    assert len(align_series([twice], rule="epoch").epochs) == 2


def test_an_unknown_rule_is_refused() -> None:
    with pytest.raises(ValueError, match="rule"):
        align_series([], rule="week")  # type: ignore[arg-type]
