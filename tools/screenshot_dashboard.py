"""Render the monitoring dashboard for every shape of network in headless Chromium,
check what is drawn, and screenshot it.

Run: ``.venv/bin/python tools/screenshot_dashboard.py [--out-dir docs] [--widths 400,1400]``.

Starts ``python -m app`` on a free loopback port with a temporary data directory
(SQLite) and the synthetic sample network, makes one network of each shape of
:data:`SHAPES` through the HTTP API, as a user would, loads
``/dashboard?network=ID&station=S`` in Debian's headless ``chromium`` at each width, reads
the page's own account of what it drew (``body[data-check]``: each chart with its points
and ticks, the sentences shown, script errors), takes a screenshot
(``OUT_DIR/dashboard-SHAPE-WIDTH.png``) and checks that it is not blank. Exits 1 with a
message when a page reports an error or a screenshot is blank.
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import contextlib
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
import websockets
from screenshot_report import FLAGS, blank, chromium

from geodesy.io import read_stations
from geodesy.samples import synthetic_moving_network
from geodesy.stations import StationSet

ROOT = Path(__file__).resolve().parents[1]
SHAPES = {
    "sample": "the synthetic sample network: one reference epoch, 120 days, alerts",
    "trajectory": "12 moving stations against their trajectories, 5 years of weekly epochs: "
    "S04 steps 20 mm at 2024.5, S09 creeps from 2023.5",
    "training": "a trajectory network still in its training window",
    "two-epochs": "the seed's Istanbul epochs: a reference and one analysed epoch",
    "one-station": "a network whose epochs hold one station (nothing can be analysed)",
    "empty": "a network without epochs",
}
LEVELS = {
    "horizontal_mm": {"warning": 10, "alarm": 15},
    "vertical_mm": {"warning": 30, "alarm": 45},
}


@contextlib.contextmanager
def service(sample_days: int = 120, **settings: str) -> Iterator[str]:
    """``python -m app`` on a free loopback port with a fresh data directory and the
    sample network (``settings``: more ``GEODESY_*`` variables, by field name); its URL."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with tempfile.TemporaryDirectory() as tmp:
        env = {
            **os.environ,
            "GEODESY_DATA_DIR": str(Path(tmp) / "var"),
            "GEODESY_PORT": str(port),
            "GEODESY_LOAD_SAMPLES": "1",
            "GEODESY_SAMPLE_NETWORK_DAYS": str(sample_days),
            "GEODESY_LOG_LEVEL": "WARNING",
            **{f"GEODESY_{k.upper()}": v for k, v in settings.items()},
        }
        log = (Path(tmp) / "server.log").open("w")
        server = subprocess.Popen(
            [sys.executable, "-m", "app"], cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT
        )
        try:
            url = f"http://127.0.0.1:{port}"
            deadline = time.monotonic() + 180
            while True:
                try:
                    with urllib.request.urlopen(url + "/readyz", timeout=2):
                        break
                except OSError:
                    if time.monotonic() > deadline or server.poll() is not None:
                        text = (Path(tmp) / "server.log").read_text()[-3000:]
                        raise RuntimeError(f"the server did not start:\n{text}") from None
                    time.sleep(0.3)
            yield url
        finally:
            server.terminate()
            server.wait(timeout=30)
            log.close()


def call(url: str, method: str, path: str, body: Any = None) -> tuple[int, Any]:
    """One JSON request; the status and the decoded body."""
    data = None if body is None else json.dumps(body).encode()
    request = urllib.request.Request(
        url + path, data=data, method=method, headers={"Content-Type": "application/json"}
    )
    try:
        with urllib.request.urlopen(request, timeout=300) as r:
            return r.status, json.loads(r.read() or b"null")
    except urllib.error.HTTPError as err:
        return err.code, json.loads(err.read() or b"null")


def _epoch(sset: StationSet) -> dict[str, Any]:
    return {
        "epoch": repr(float(sset.epoch or 0.0)) if sset.epoch is not None else None,
        "stations": [
            {"id": sid, "xyz": sset.xyz[k].tolist(), "cov": sset.cov[k].tolist()}
            for k, sid in enumerate(sset.ids)
        ],
    }


def _network(url: str, name: str, epochs: list[StationSet], **body: Any) -> str:
    status, net = call(url, "POST", "/v1/networks", {"name": name, "thresholds": LEVELS, **body})
    if status != 201:
        raise RuntimeError(f"POST /v1/networks {name}: {status} {net}")
    for e in epochs:
        call(url, "POST", f"/v1/networks/{net['id']}/epochs", _epoch(e))
    return str(net["id"])


def make_shapes(url: str) -> dict[str, tuple[str, str | None]]:
    """One network of each of :data:`SHAPES`: its id and the station to show."""
    _, networks = call(url, "GET", "/v1/networks")
    sample = next(n["id"] for n in networks if n["name"].startswith("synthetic"))
    weekly = synthetic_moving_network(years=5.0).epochs[::7]
    trajectory = {"model": "trajectory", "training": {"start": "2020-01-01", "end": "2021-06-30"}}
    istanbul = [
        read_stations(ROOT / "data" / name, epoch=None)
        for name in ("istanbul_1997-10.csv", "istanbul_1998-03.csv")
    ]
    lone = [e.subset(("S01",)) for e in weekly[:3]]
    return {
        "sample": (sample, "S07"),
        "trajectory": (_network(url, "moving", weekly, reference=trajectory), "S04"),
        "training": (_network(url, "in-training", weekly[:12], reference=trajectory), None),
        "two-epochs": (_network(url, "istanbul", istanbul), "IST3"),
        "one-station": (_network(url, "one-station", lone), None),
        "empty": (_network(url, "empty", []), None),
    }


DATA_CHECK = "document.body ? (document.body.dataset.check || '') : ''"
"""What the dashboard reports of itself once drawn (its body's data-check, JSON)."""


def page_check(
    page: str, width: int, height: int, png: Path | None = None, expression: str = DATA_CHECK
) -> dict[str, Any]:
    """Load ``page`` in headless Chromium with a viewport of exactly ``width`` x ``height``
    CSS px (DevTools ``Emulation.setDeviceMetricsOverride``: a window cannot be narrower
    than 500 px; below 800 px as a phone, so the viewport tag counts); ``expression``
    (JavaScript giving a JSON text, or '' while the page is not ready: by default the
    dashboard's data-check), decoded, once it is not empty; with ``png``, a screenshot
    of the whole page."""
    return asyncio.run(_page_check(page, width, height, png, expression))


async def _page_check(
    page: str, width: int, height: int, png: Path | None, expression: str
) -> dict[str, Any]:
    # chromium's helper processes may still write to the profile as it exits
    with tempfile.TemporaryDirectory(ignore_cleanup_errors=True) as profile:
        browser = subprocess.Popen(
            [chromium(), *FLAGS, f"--user-data-dir={profile}", "--remote-debugging-port=0",
             "about:blank"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )  # fmt: skip
        try:
            port_file = Path(profile) / "DevToolsActivePort"
            deadline = time.monotonic() + 60
            while not port_file.exists() or len(port_file.read_text().split()) < 2:
                if time.monotonic() > deadline:
                    raise RuntimeError("chromium did not open its DevTools port")
                await asyncio.sleep(0.1)
            port = int(port_file.read_text().split()[0])
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10) as r:
                target = next(t for t in json.load(r) if t["type"] == "page")
            async with websockets.connect(target["webSocketDebuggerUrl"], max_size=None) as ws:
                ids = iter(range(1, 1_000_000))

                async def send(method: str, **params: Any) -> dict[str, Any]:
                    n = next(ids)
                    await ws.send(json.dumps({"id": n, "method": method, "params": params}))
                    while True:
                        reply = json.loads(await ws.recv())
                        if reply.get("id") == n:
                            if "error" in reply:
                                raise RuntimeError(f"{method}: {reply['error']}")
                            return dict(reply.get("result", {}))

                await send(
                    "Emulation.setDeviceMetricsOverride",
                    width=width, height=height, deviceScaleFactor=1, mobile=width < 800,
                )  # fmt: skip
                await send("Page.navigate", url=page)
                deadline = time.monotonic() + 90
                check = ""
                while not check:
                    if time.monotonic() > deadline:
                        return {"status": "error", "errors": ["the page set no data-check"]}
                    await asyncio.sleep(0.25)
                    got = await send("Runtime.evaluate", expression=expression)
                    check = got["result"].get("value", "")
                if png is not None:
                    shot = await send(
                        "Page.captureScreenshot", format="png", captureBeyondViewport=True
                    )
                    png.write_bytes(base64.b64decode(shot["data"]))
                return dict(json.loads(check))
        finally:
            browser.terminate()
            browser.wait(timeout=30)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out-dir", default="docs", help="folder of the screenshots")
    parser.add_argument("--widths", default="400,1400", help="page widths (px)")
    parser.add_argument("--shapes", default=",".join(SHAPES), help="comma-separated")
    opts = parser.parse_args()
    out = Path(opts.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    failed = []
    with service() as url:
        shapes = make_shapes(url)
        for shape in opts.shapes.split(","):
            network, station = shapes[shape]
            page = f"{url}/dashboard?network={network}" + (f"&station={station}" if station else "")
            for width in map(int, opts.widths.split(",")):
                png = out / f"dashboard-{shape}-{width}.png"
                check = page_check(page, width, 2400 if width < 800 else 1500, png)
                charts = ", ".join(
                    f"{c['id']} {c['points']} pts {c['xticks']}x{c['yticks']} ticks"
                    for c in check.get("charts", [])
                )
                print(f"{shape} @ {width}px: {check.get('status')}; {charts or 'no chart'}")
                for sentence in check.get("sentences", []):
                    print(f"    {sentence}")
                if check.get("status") != "ok" or blank(png):
                    failed.append(f"{shape} @ {width}: {check.get('errors') or 'blank'}")
    for f in failed:
        print("FAILED: " + f, file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
