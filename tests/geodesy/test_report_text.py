"""Reports draw station ids as they are: an id that looks like mathtext is a name (it made
matplotlib fail and no report was written)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from geodesy.frames import AXES_LABELS
from geodesy.monitoring import StationSeries, Thresholds
from geodesy.pairing import pair_epochs
from geodesy.report import figures
from geodesy.report.document import build_report, render_html

ODD = ("S$\\frac{$", "$x^2$", "A_1$", "IST4", "IST5")


def test_ids_that_look_like_mathtext_are_drawn_as_names(istanbul) -> None:
    source, target = (replace(e, ids=ODD) for e in istanbul)
    content = build_report(pair_epochs(source, target), source_name="a", target_name="b")
    html = render_html(content)
    assert html.count("data:image/png;base64") >= 3 and "S$\\frac{$" in html
    series = StationSeries(ODD[0], np.array([2020.0, 2020.1]), np.zeros((2, 3)), np.ones((2, 3)),
                           ("ok", "warning"))  # fmt: skip
    png = figures.station_series(series, Thresholds(10, 20, 30, 60), AXES_LABELS["enu"])
    assert png.startswith(b"\x89PNG")
