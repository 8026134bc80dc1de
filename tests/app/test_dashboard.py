"""The monitoring dashboard in Debian's headless Chromium against a real server (``python
-m app``, SQLite), one network of each shape made through the HTTP API
(``tools/screenshot_dashboard.py``), at 400 and 1400 px: what the page says it drew
(charts, their points and ticks, the map's stations, the sentences in place of empty
panels) and no script error; API errors as sentences."""

from __future__ import annotations

import datetime as dt
import json
import sys
import urllib.request
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))
from screenshot_dashboard import SHAPES, make_shapes, page_check, service  # noqa: E402

from geodesy.epochs import decimal_year  # noqa: E402

STATION_CHARTS = {
    "position-East",
    "position-North",
    "position-Up",
    "deviation-horizontal",
    "deviation-vertical",
}
WIDTHS = (400, 1400)


@pytest.fixture(scope="module")
def shapes(chromium: str):
    with service() as url:
        yield url, make_shapes(url)


def _get(url: str) -> dict:
    with urllib.request.urlopen(url, timeout=60) as r:
        return json.load(r)


def _page(url: str, network: str, station: str | None) -> str:
    return f"{url}/dashboard?network={network}" + (f"&station={station}" if station else "")


@pytest.mark.slow
@pytest.mark.parametrize("width", WIDTHS)
@pytest.mark.parametrize("shape", list(SHAPES))
def test_every_network_shape_is_drawn(shapes, shape: str, width: int) -> None:
    url, made = shapes
    network, station = made[shape]
    check = page_check(_page(url, network, station), width, 900)
    assert check["status"] == "ok" and check["errors"] == [], check
    assert check["width"] == width
    charts = {c["id"]: c for c in check["charts"]}
    sentences = " | ".join(check["sentences"])
    for c in charts.values():  # every chart fits the page and has real axes
        assert c["width_px"] <= width - 20, c
        assert c["xticks"] >= 3 and c["yticks"] >= 2, c
    status = _get(f"{url}/v1/networks/{network}/status")
    if shape in ("sample", "trajectory", "two-epochs"):
        series = _get(f"{url}/v1/networks/{network}/timeseries?station={station}")
        epochs = [p["epoch"] for p in series["points"]]
        assert set(charts) == STATION_CHARTS | {"parameters"}
        for name in STATION_CHARTS:
            assert charts[name]["points"] == len(epochs)
        x0, x1 = (decimal_year(_utc(s)) for s in charts["position-East"]["x_range_s"])
        assert x0 <= epochs[0] and epochs[-1] <= x1  # the axis spans the data
        assert check["map"] == len(status["stations"]) and check["station"] == 5
        network_epochs = _get(f"{url}/v1/networks/{network}/parameters")["points"]
        assert charts["parameters"]["points"] == len(network_epochs)
        assert "Line: where it is expected" in sentences
    if shape == "sample":
        assert check["map"] == 12 and len(epochs) == 119  # the reference + 119 analysed
    if shape == "trajectory":
        assert "its trajectory fitted on the training window" in sentences
        assert "Shaded: the training window" in sentences
        states = {s["id"]: s["state"] for s in status["stations"]}
        assert states["S04"] == "alarm" and "No alert" not in sentences  # the step
    if shape == "two-epochs":
        assert len(epochs) == 1 and "Only 1 epoch so far" in sentences
        x0, x1 = charts["position-East"]["x_range_s"]
        assert x1 - x0 == pytest.approx(60 * 86400)  # a month either side of the epoch
    if shape == "training":
        assert not charts and check["map"] == 0
        assert "Training: 12 epochs stored. The trajectory of each station is fitted" in sentences
        assert "No station positions yet" in sentences
    if shape == "one-station":
        assert not charts
        assert "Only the reference epoch (2020.0000) so far" in sentences
    if shape == "empty":
        assert not charts and "No epoch yet: ingest epochs with POST" in sentences
    if shape not in ("sample", "trajectory"):
        assert "No alert: no station has changed its state" in sentences


def _utc(seconds: float) -> dt.datetime:
    return dt.datetime.fromtimestamp(seconds, dt.UTC).replace(tzinfo=None)


@pytest.mark.slow
def test_a_service_with_keys_says_what_is_missing(chromium: str) -> None:
    """Without the key the page says what to do, not a status code."""
    with service(sample_days=0, api_keys="s3cret") as url:
        check = page_check(f"{url}/dashboard", 400, 900)
    assert check["status"] == "ok" and check["errors"] == []
    assert check["apiError"].startswith("Could not read the networks: Unauthorized")
    assert check["apiError"].endswith("Enter the service's API key above.")


@pytest.mark.slow
def test_an_operator_tile_url_gives_the_map_a_base(chromium: str) -> None:
    """The tiles come from the URL the operator sets: here another server on loopback,
    as a tile server would be (a PNG it serves; nothing leaves the machine)."""
    with service(sample_days=0) as url:
        tiles = url + "/static/vendor/leaflet-1.9.4/images/layers.png?z={z}&x={x}&y={y}"
        with service(sample_days=20, tile_url=tiles, tile_attribution="test tiles") as other:
            network = _get(f"{other}/v1/networks")[0]["id"]
            check = page_check(f"{other}/dashboard?network={network}", 1400, 900)
    assert check["status"] == "ok" and check["map"] == 12
    assert check["tiles"] > 0


def test_the_pages_and_their_libraries_are_served(client) -> None:
    page = client.get("/dashboard")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    assert '<meta name="viewport"' in page.text
    for path in (
        "/static/dashboard.js",
        "/static/vendor/uplot-1.6.32/uPlot.iife.min.js",
        "/static/vendor/leaflet-1.9.4/leaflet.js",
    ):
        assert path in page.text and client.get(path).status_code == 200
    assert "http" not in page.text.replace("http-equiv", "")  # nothing from elsewhere
    assert client.get("/dashboard/config.json").json() == {
        "tile_url": None,
        "tile_attribution": "",
    }
    assert "/dashboard" in client.get("/").text
