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


def test_the_time_axis_of_a_short_series_spans_its_epochs() -> None:
    """A network of two epochs has one analysed epoch: its axis spanned 1900-2100."""
    lo, hi = figures._epoch_range(np.array([2020.5]), None)
    assert (lo, hi) == (2020.5 - figures.MIN_PAD_YR, 2020.5 + figures.MIN_PAD_YR)
    lo, hi = figures._epoch_range(np.array([2020.0, 2024.0]), (2019.0, 2020.0))
    assert (lo, hi) == (2019.0 - 0.25, 2024.0 + 0.25)  # the training window counts
    assert AXES_LABELS["enu"].described() == "local system (East, North, Up)"
    assert (
        AXES_LABELS["enu"].described(AXES_LABELS["enu"].report_order).endswith("(North, East, Up)")
    )
