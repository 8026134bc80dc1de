"""Render the HTML report of the sample data in headless Chromium, screenshot it, check it.

Run: ``.venv/bin/python tools/screenshot_report.py [--out docs/report.png]``. Needs
Debian's ``chromium`` (``apt-get install chromium``). Writes the report with
``geodesy demo``, loads it in headless Chromium, reads the page's own check (every
image decoded, no script error: ``body[data-check]``) from the DOM after load,
takes a full-page screenshot and checks that it is a non-blank PNG. Exits 1 with a
message when any check fails.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from geodesy.cli import main as geodesy

FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
]


def chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    raise SystemExit("chromium not found: apt-get install chromium")


def render(page: Path | str, png: Path, *, width: int = 1100, height: int = 3900) -> str:
    """Screenshot ``page`` (a file or a URL) into ``png``; returns the page's data-check."""
    url = page.as_uri() if isinstance(page, Path) else page
    with tempfile.TemporaryDirectory() as profile:
        base = [chromium(), *FLAGS, f"--user-data-dir={profile}", f"--window-size={width},{height}"]
        dom = subprocess.run(
            [*base, "--virtual-time-budget=5000", "--dump-dom", url],
            capture_output=True,
            text=True,
            timeout=120,
            check=True,
        ).stdout
        subprocess.run(
            [*base, "--virtual-time-budget=5000", f"--screenshot={png}", url],
            capture_output=True,
            timeout=120,
            check=True,
        )
    m = re.search(r'data-check="([^"]*)"', dom)
    return m.group(1) if m else "no data-check: the page's load handler did not run"


def blank(png: Path) -> bool:
    """True when the screenshot is a single colour."""
    import matplotlib.image as mpimg

    img = mpimg.imread(png)
    return float(img.std()) < 1e-3


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default="docs/report.png", help="screenshot PNG")
    opts = parser.parse_args()
    out = Path(opts.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        html = Path(tmp) / "report.html"
        if geodesy(["demo", "-o", str(html)]) != 0:
            print("geodesy demo failed", file=sys.stderr)
            return 1
        check = render(html, out)
    print(f"page check: {check}; screenshot: {out.resolve()}")
    if not check.startswith("ok") or blank(out):
        print(
            "FAILED: " + (check if not check.startswith("ok") else "blank screenshot"),
            file=sys.stderr,
        )
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
