"""Schema-driven fuzzing of every operation (schemathesis): no 5xx, errors are problem documents."""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest
import schemathesis
from hypothesis import HealthCheck, settings

from app.config import Settings
from app.main import create_app

# schemathesis parametrises from the schema at collection, so the app is built here, on a
# temporary data directory that the fixture below removes after the module.
_DATA = tempfile.TemporaryDirectory(prefix="geodesy-fuzz-")
APP = create_app(Settings(data_dir=Path(_DATA.name) / "var", load_samples=False, max_upload_mb=1.0))
schema = schemathesis.openapi.from_asgi("/openapi.json", APP)


@pytest.fixture(scope="module", autouse=True)
def _cleanup():
    yield
    APP.state.jobs.shutdown()
    _DATA.cleanup()


@schema.parametrize()
@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
def test_api(case) -> None:
    response = case.call()
    assert response.status_code < 500, (
        f"{case.method} {case.path}: {response.status_code} {response.text[:500]}"
    )
    if response.status_code >= 400:
        content_type = response.headers["content-type"]
        content_type = content_type[0] if isinstance(content_type, list) else content_type
        assert content_type.startswith("application/problem+json"), content_type
        body = response.json()
        assert {"type", "title", "status", "detail"} <= body.keys()
