"""Schema-driven fuzzing of every operation (schemathesis): no 5xx, errors are problem documents."""

from __future__ import annotations

import tempfile
from collections.abc import Iterator
from contextlib import ExitStack
from pathlib import Path

import pytest
import schemathesis
from fastapi import FastAPI
from hypothesis import HealthCheck, settings
from schemathesis.checks import positive_data_acceptance

from app.config import Settings
from app.main import create_app
from tests.postgres import fresh_database

# schemathesis parametrises from the schema at collection, before any fixture exists: the
# schema is read from an app built here (the OpenAPI document depends on no database), and
# every case is sent to the app of the `service` fixture, one per database.
_SCHEMA_DIR = tempfile.TemporaryDirectory(prefix="geodesy-fuzz-schema-")
KEY = "fuzz-key"  # with a key configured, the authentication checks have something to check


def _settings(data_dir: Path, database_url: str | None) -> Settings:
    return Settings(
        data_dir=data_dir,
        database_url=database_url,
        load_samples=False,
        max_upload_mb=1.0,
        api_keys=KEY,
        allowed_hosts="*",  # schemathesis' own host name (the guard has tests of its own)
    )


schema = schemathesis.openapi.from_asgi(
    "/openapi.json", create_app(_settings(Path(_SCHEMA_DIR.name) / "var", None))
)


@pytest.fixture(scope="module", params=["sqlite", "postgresql"])
def service(request, tmp_path_factory) -> Iterator[FastAPI]:
    """The service on SQLite and on PostgreSQL (a database of its own for the module)."""
    with ExitStack() as stack:
        url = None
        if request.param == "postgresql":
            server = request.getfixturevalue("postgres_server")
            url = stack.enter_context(fresh_database(server))
        app = create_app(_settings(tmp_path_factory.mktemp("fuzz") / "var", url))
        yield app
        app.state.jobs.shutdown()
        app.state.db.engine.dispose()


@pytest.fixture(scope="module", autouse=True)
def _cleanup() -> Iterator[None]:
    yield
    _SCHEMA_DIR.cleanup()


@schema.parametrize()
@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
def test_api(case, service: FastAPI) -> None:
    """All of schemathesis' checks: no server error, only documented status codes, content
    types and response shapes; every error a problem document."""
    response = case.call(app=service, headers={"X-API-Key": KEY})
    # A schema-valid request may still be invalid data (an epoch outside 1900-2200, a
    # station with neither cov nor sigma): 422 is its documented answer, so the check
    # that schema-valid data is accepted is the one left out.
    case.validate_response(response, excluded_checks=[positive_data_acceptance])
    if response.status_code >= 400:
        content_type = response.headers["content-type"]
        content_type = content_type[0] if isinstance(content_type, list) else content_type
        assert content_type.startswith("application/problem+json"), content_type
        body = response.json()
        assert {"type", "title", "status", "detail"} <= body.keys()
