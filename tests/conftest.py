"""Shared fixtures: the Istanbul network of seed 001."""

from __future__ import annotations

from pathlib import Path

import pytest

from geodesy.io import read_station_csv
from geodesy.pairing import pair_epochs
from geodesy.stations import StationSet

DATA = Path(__file__).resolve().parent.parent / "data"


@pytest.fixture(scope="session")
def istanbul() -> tuple[StationSet, StationSet]:
    """Epochs 1997-10 (source) and 1998-03 (target), covariances in m^2."""
    pair = pair_epochs(
        read_station_csv(DATA / "istanbul_1997-10.csv"),
        read_station_csv(DATA / "istanbul_1998-03.csv"),
    )
    return pair.source, pair.target
