"""Schema-driven fuzzing of every operation (schemathesis): no 5xx, errors are problem documents."""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.checks import positive_data_acceptance

from app.config import Settings
from app.main import create_app

# schemathesis parametrises from the schema at collection, so the app is built here, on a
# temporary data directory that the fixture below removes after the module.
_DATA = tempfile.TemporaryDirectory(prefix="geodesy-fuzz-")
KEY = "fuzz-key"  # with a key configured, the authentication checks have something to check
APP = create_app(
    Settings(
        data_dir=Path(_DATA.name) / "var",
        load_samples=False,
        max_upload_mb=1.0,
        api_keys=KEY,
        allowed_hosts="*",  # schemathesis' own host name (the guard has tests of its own)
    )
)
schema = schemathesis.openapi.from_asgi("/openapi.json", APP)


@pytest.fixture(scope="module", autouse=True)
def _cleanup():
    yield
    APP.state.jobs.shutdown()
    _DATA.cleanup()


@schema.parametrize()
@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
def test_api(case) -> None:
    """All of schemathesis' checks: no server error, only documented status codes, content
    types and response shapes; every error a problem document."""
    response = case.call(headers={"X-API-Key": KEY})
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
