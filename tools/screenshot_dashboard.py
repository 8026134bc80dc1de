"""Render the monitoring dashboard of a running service in headless Chromium and check it.

Run: ``.venv/bin/python tools/screenshot_dashboard.py [--out docs/dashboard.png]``.
Starts ``python -m app`` on a free loopback port with a temporary data directory and the
synthetic sample network (``--days`` daily epochs), loads ``/dashboard`` in Debian's
headless ``chromium``, reads the page's own check (``body[data-check]``: every chart
drawn, no script error), takes a screenshot and checks that it is not blank. Exits 1
with a message when a check fails.
"""

from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from screenshot_report import blank, render

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default="docs/dashboard.png", help="screenshot PNG")
    parser.add_argument("--days", type=int, default=240, help="epochs of the sample network")
    opts = parser.parse_args()
    out = Path(opts.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with tempfile.TemporaryDirectory() as tmp:
        env = {
            **os.environ,
            "GEODESY_DATA_DIR": str(Path(tmp) / "var"),
            "GEODESY_PORT": str(port),
            "GEODESY_LOAD_SAMPLES": "1",
            "GEODESY_SAMPLE_NETWORK_DAYS": str(opts.days),
            "GEODESY_LOG_LEVEL": "WARNING",
        }
        server = subprocess.Popen([sys.executable, "-m", "app"], cwd=ROOT, env=env)
        try:
            url = f"http://127.0.0.1:{port}"
            deadline = time.monotonic() + 120
            while True:
                try:
                    with urllib.request.urlopen(url + "/readyz", timeout=2):
                        break
                except OSError:
                    if time.monotonic() > deadline or server.poll() is not None:
                        print("the server did not start", file=sys.stderr)
                        return 1
                    time.sleep(0.3)
            check = render(url + "/dashboard", out, width=1400, height=1300)
        finally:
            server.terminate()
            server.wait(timeout=30)
    print(f"page check: {check}; screenshot: {out.resolve()}")
    if not check.startswith("ok") or blank(out):
        print("FAILED: " + (check if not check.startswith("ok") else "blank"), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
