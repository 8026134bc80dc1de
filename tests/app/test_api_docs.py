"""/docs (Swagger UI) and /redoc (ReDoc) render in Debian's headless Chromium on this
machine's closed network, against a real server: every operation is drawn and every
resource the page loaded came from the service itself (they came from a CDN, and the
page stayed blank without internet)."""

from __future__ import annotations

import json
import sys
import urllib.request
from pathlib import Path

import pytest

from tests.app.conftest import (
    assert_problem,
)

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))
from screenshot_dashboard import page_check, service  # noqa: E402

PAGES = {
    "/docs": ".opblock",  # one per operation
    "/redoc": '[data-section-id^="operation/"]',
}


def _drawn(selector: str) -> str:
    """JavaScript: '' until ``selector`` matches, then the count and the resources loaded."""
    return (
        "(() => { const n = document.querySelectorAll(" + json.dumps(selector) + ").length;"
        " return n ? JSON.stringify({drawn: n, resources: performance"
        ".getEntriesByType('resource').map(e => e.name)}) : ''; })()"
    )


@pytest.fixture(scope="module")
def url(chromium: str):
    with service(sample_days=0) as url:
        yield url


@pytest.mark.parametrize("page", list(PAGES))
def test_the_api_reference_renders_offline(url: str, page: str) -> None:
    with urllib.request.urlopen(url + "/openapi.json", timeout=30) as r:
        spec = json.load(r)
    operations = sum(len(methods) for methods in spec["paths"].values())
    check = page_check(url + page, 1400, 900, expression=_drawn(PAGES[page]))
    assert check.get("drawn") == operations, check
    foreign = [u for u in check["resources"] if not u.startswith(url)]
    assert foreign == [] and check["resources"], check


# the contract: methods, keys, declared problem responses


def test_405_has_allow_and_unknown_v1_paths_need_the_key(app_client) -> None:
    with app_client(api_keys="k1") as c:
        r = c.delete("/v1/similarity", headers={"X-API-Key": "k1"})
        assert_problem(r, 405)
        assert r.headers["allow"] == "POST"
        assert_problem(c.get("/v1/no-such-thing"), 401)
        assert_problem(c.get("/v1/no-such-thing", headers={"X-API-Key": "wrong"}), 403)
        assert_problem(c.get("/v1/no-such-thing", headers={"X-API-Key": "k1"}), 404)
        assert c.get("/healthz").status_code == 200  # health stays open


def test_openapi_declares_the_problem_responses(client) -> None:
    spec = client.get("/openapi.json").json()
    for path, operations in spec["paths"].items():
        for method, op in operations.items():
            for status in ("404", "422", "500"):
                content = op["responses"][status]["content"]
                assert "application/problem+json" in content, (method, path, status)
            if path.startswith("/v1"):
                assert {"401", "403", "413", "429"} <= op["responses"].keys(), (method, path)
