"""A date picks the record of that day from a daily series whose records are at noon
(PBO .pos): it was "no record within half a day of 2007.0000; the nearest is 2006.9986"
(the noon record is exactly half a day from the date's midnight, and so is the day
before's)."""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import pytest

from geodesy.epochs import decimal_year
from geodesy.exceptions import StationFileError
from geodesy.io import read_stations

P156 = Path(__file__).resolve().parents[3] / "data" / "timeseries" / "P156.pbo.final_igs08.pos"


@pytest.mark.parametrize("day", ["2007-01-01", "2010-06-15", "2008-02-29"])
def test_a_date_takes_the_noon_record_of_that_day(day: str) -> None:
    s = read_stations(P156, epoch=day)
    noon = dt.datetime.fromisoformat(day) + dt.timedelta(hours=12)
    assert s.epochs[0] == pytest.approx(decimal_year(noon), abs=1e-9)


def test_a_decimal_year_takes_the_nearest_record_and_far_ones_are_refused() -> None:
    afternoon = decimal_year(dt.datetime(2006, 8, 11, 15))  # nearer that noon than the next
    s = read_stations(P156, epoch=afternoon)
    assert s.epochs[0] == pytest.approx(decimal_year(dt.datetime(2006, 8, 11, 12)), abs=1e-9)
    s = read_stations(P156, epoch=2006.6)  # 2006-08-07 24:00: two noons as near, the later
    assert s.epochs[0] == pytest.approx(decimal_year(dt.datetime(2006, 8, 8, 12)), abs=1e-9)
    with pytest.raises(StationFileError, match="no record within half a day of 1990"):
        read_stations(P156, epoch="1990-01-01")
