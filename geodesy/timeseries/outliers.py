"""Outlier screening of a series before its trajectory fit (interquartile range of the
residuals of a robust line)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from geodesy.epochs import EpochLike
from geodesy.exceptions import OptionError
from geodesy.timeseries.model import SEASONAL_PERIODS_YR, Postseismic
from geodesy.timeseries.series import TimeSeries
from geodesy.timeseries.trajectory import fit_trajectory

OUTLIER_IQR_FACTOR = 3.0
"""Residuals beyond this many interquartile ranges outside the quartiles are outliers."""


def screen_outliers(
    series: TimeSeries,
    *,
    factor: float = OUTLIER_IQR_FACTOR,
    periods_yr: Sequence[float] = SEASONAL_PERIODS_YR,
    steps: Sequence[EpochLike] = (),
    postseismic: Sequence[Postseismic] = (),
) -> TimeSeries:
    """``series`` without its outliers: records whose residual to a white-noise trajectory
    lies, in any component, more than ``factor`` interquartile ranges below the first or
    above the third quartile (an IQR rule: a few wild days do not move the quartiles).
    The result's notes say how many records were removed and the first line."""
    if not factor > 0:
        raise OptionError(
            f"factor: expected a positive number of interquartile ranges, got {factor}."
        )
    fit = fit_trajectory(
        series, noise="white", periods_yr=periods_yr, steps=steps, postseismic=postseismic
    )
    r = np.column_stack([c.residuals_m for c in fit.components])
    q1, q3 = np.percentile(r, [25, 75], axis=0)
    iqr = q3 - q1
    bad = np.any((r < q1 - factor * iqr) | (r > q3 + factor * iqr), axis=1)
    if not bad.any():
        return series
    note = (
        f"{series.station}: {int(bad.sum())} of {len(series)} records removed as outliers "
        f"(residual beyond {factor:g} IQR; the first at line {int(series.lines[np.argmax(bad)])})."
    )
    return series.select(~bad, note)
