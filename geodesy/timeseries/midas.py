"""MIDAS: the median velocity of pairs of records one year apart (Blewitt et al. 2016).

For every record, the first record at least one year later (less half a day, to allow
the time of day) and at most ``1 + MAX_EXTRA_YR`` years later is its pair, and
likewise one year earlier, so that the selection is symmetric in time; a pair that
spans a step is dropped. Each pair gives a velocity ``(y_j - y_i) / (t_j - t_i)``; with
``m`` their median and ``s = 1.4826 median |v - m|``, the velocities beyond ``2 s`` are
dropped and the median of the rest is the MIDAS velocity. Its standard deviation is
``1.2533 s' / sqrt(n / 4)`` with ``s'`` the scaled MAD of the kept velocities and
``n`` their number, the ``4`` counting about four pairs per independent year-pair
of the daily data (Blewitt et al.). Insensitive to steps, outliers and seasonal
terms (a year apart, the annual term cancels); no noise model.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from geodesy._typing import FloatArray
from geodesy.epochs import EpochLike, parse_epoch
from geodesy.exceptions import InputShapeError
from geodesy.timeseries.series import TimeSeries

HALF_DAY_YR = 0.5 / 365.25
MAX_EXTRA_YR = 0.1
"""How far beyond one year the partner record may lie (years)."""
MIN_PAIRS = 10


@dataclass(frozen=True)
class MidasVelocity:
    """MIDAS velocities of a station (E, N, U)."""

    station: str
    velocity_mm_per_yr: FloatArray
    velocity_sigma_mm_per_yr: FloatArray
    pairs: int
    kept: tuple[int, int, int]


def _pairs(t: FloatArray, steps: FloatArray) -> tuple[np.ndarray, np.ndarray]:
    later = np.searchsorted(t, t + 1.0 - HALF_DAY_YR)
    ok = later < len(t)
    i = np.flatnonzero(ok)
    j = later[ok]
    ok = t[j] - t[i] <= 1.0 + MAX_EXTRA_YR
    fwd = set(zip(i[ok].tolist(), j[ok].tolist(), strict=True))
    earlier = np.searchsorted(t, t - 1.0 + HALF_DAY_YR, side="right") - 1
    ok = earlier >= 0
    j = np.flatnonzero(ok)
    i = earlier[ok]
    ok = t[j] - t[i] <= 1.0 + MAX_EXTRA_YR
    pairs = np.array(sorted(fwd | set(zip(i[ok].tolist(), j[ok].tolist(), strict=True))))
    if pairs.size == 0:
        return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
    a, b = pairs[:, 0], pairs[:, 1]
    across = np.zeros(len(a), dtype=bool)
    for s in steps:
        across |= (t[a] < s) & (t[b] >= s)
    return a[~across], b[~across]


def midas_velocity(series: TimeSeries, steps: Sequence[EpochLike] = ()) -> MidasVelocity:
    """The MIDAS velocity (mm/yr) and its sigma of each component of ``series``.

    Raises
    ------
    InputShapeError
        Fewer than 10 pairs one year apart (a series shorter than a year).
    """
    t = series.epochs
    a, b = _pairs(t, np.array([parse_epoch(s) for s in steps]))
    if len(a) < MIN_PAIRS:
        raise InputShapeError(
            f"midas_velocity: {series.station} has {len(a)} pairs of records one year apart; "
            f"at least {MIN_PAIRS} are needed (a series of more than a year)."
        )
    v = (series.enu_m[b] - series.enu_m[a]) / (t[b] - t[a])[:, None]
    velocity, sigma, kept = np.empty(3), np.empty(3), []
    for k in range(3):
        m = np.median(v[:, k])
        s = 1.4826 * np.median(np.abs(v[:, k] - m))
        keep = v[np.abs(v[:, k] - m) <= 2 * s, k]
        velocity[k] = np.median(keep)
        s_kept = 1.4826 * np.median(np.abs(keep - velocity[k]))
        sigma[k] = 1.2533 * s_kept / np.sqrt(len(keep) / 4.0)
        kept.append(len(keep))
    return MidasVelocity(
        series.station, velocity * 1e3, sigma * 1e3, len(a), (kept[0], kept[1], kept[2])
    )
