"""Shared fixtures: the Istanbul network of seed 001."""

from __future__ import annotations

import os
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


@pytest.fixture(scope="session")
def postgres_server():
    """URL of a PostgreSQL server (a throwaway cluster started here, or the one in
    GEODESY_TEST_DATABASE_URL); skipped where PostgreSQL is not installed, except in CI."""
    from tests.postgres import Cluster, find_bindir

    given = os.environ.get("GEODESY_TEST_DATABASE_URL")
    if given:
        yield given.rstrip("/")
        return
    bindir = find_bindir()
    if bindir is None:
        missing("PostgreSQL", "postgresql")
    cluster = Cluster(bindir)
    try:
        yield cluster.url
    finally:
        cluster.stop()


@pytest.fixture(params=["sqlite", "postgresql"])
def database_url(request):
    """Every service test runs on SQLite (the default, in the data directory) and PostgreSQL."""
    if request.param == "sqlite":
        yield None
        return
    from tests.postgres import fresh_database

    with fresh_database(request.getfixturevalue("postgres_server")) as url:
        yield url


def missing(what: str, package: str) -> None:
    """Skip a test whose real component is not installed here; on CI (which installs it,
    .ci/run) that is a failure, never a silent skip."""
    if os.environ.get("CI"):
        pytest.fail(f"{what} is missing on CI (.ci/run installs Debian's {package})")
    pytest.skip(f"{what} is not installed (apt-get install {package})")


@pytest.fixture(scope="session")
def chromium() -> str:
    """The path of Debian's chromium (tests that render pages in it)."""
    import shutil

    path = shutil.which("chromium")
    if path is None:
        missing("chromium", "chromium")
    return str(path)
