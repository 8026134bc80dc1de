"""The monitoring dashboard in Debian's headless Chromium, against a real server with the
synthetic sample network: every chart drawn, no script error, a non-blank screenshot."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_the_dashboard_draws_the_sample_network(tmp_path: Path, chromium: str) -> None:
    png = tmp_path / "dashboard.png"
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "tools" / "screenshot_dashboard.py"),
            "--out",
            str(png),
            "--days",
            "120",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-3000:] + proc.stdout
    assert "page check: ok: 12 stations, 3 series panels, 3 parameter panels" in proc.stdout


def test_the_pages_are_served(client) -> None:
    page = client.get("/dashboard")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    assert "/static/dashboard.js" in page.text
    script = client.get("/static/dashboard.js")
    assert script.status_code == 200 and "refresh" in script.text
    assert "/dashboard" in client.get("/").text
