"""A search for undocumented steps: every record tried, the best kept while BIC improves.

At the noise of the current fit (its index and amplitudes fixed), adding a step ``h``
(0 before a record, 1 from it on) to the trajectory of one component lowers the
generalised residual sum of squares by

    Delta = (h^T S^-1 r)^2 / (h^T S^-1 h - q^T (X^T S^-1 X)^-1 q),   q = X^T S^-1 h,

``S`` the records' covariance, ``r`` the residuals; a step is one epoch and three
offsets (E, N, U), so its statistic is the sum of the three ``Delta``. For all records
at once this costs O(n) after a few solves: ``h^T S^-1 r`` and ``q`` are reverse
cumulative sums of ``S^-1 r`` and ``S^-1 X``, and ``h^T S^-1 h`` comes from the diagonal
of the Toeplitz inverse (:meth:`~geodesy.timeseries.noise.RecordPrecision.step_quadratic`).
The best record is kept if its statistic exceeds the BIC penalty of its four new
parameters, ``4 ln n`` (three offsets and the epoch, which the search chose), the
trajectory and its noise are fitted again with it, and the search repeats. Under
time-correlated noise this is what keeps its wander from being taken for steps: the
same data scanned with white noise find many.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from geodesy._typing import FloatArray
from geodesy.epochs import EpochLike, decimal_year, parse_epoch, to_datetime
from geodesy.exceptions import OptionError
from geodesy.timeseries.model import (
    SEASONAL_PERIODS_YR,
    TRAJECTORY_NOISE,
    ComponentFit,
    NoiseModel,
    Postseismic,
    Trajectory,
)
from geodesy.timeseries.noise import RecordPrecision, one_blas_thread
from geodesy.timeseries.series import TimeSeries, days_since_first
from geodesy.timeseries.trajectory import fit_trajectory

MIN_RECORDS_EACH_SIDE = 10
"""A step is sought only where at least this many records lie between it and the ends
of the series and every other step (a burst of outliers is not a pair of steps)."""


@dataclass(frozen=True)
class FoundStep:
    """A step the search kept: its epoch (00:00 of the day of the first record after it,
    decimal year), the statistic that kept it, and its size and sigma in the final fit."""

    epoch: float
    statistic: float
    size_mm: FloatArray  # (3,) E, N, U
    sigma_mm: FloatArray  # (3,)


@dataclass(frozen=True)
class StepSearch:
    """The steps found, in the order found, and the final trajectory (given and found
    steps); ``penalty`` is the statistic a step had to exceed."""

    steps: tuple[FoundStep, ...]
    trajectory: Trajectory
    penalty: float


def find_steps(
    series: TimeSeries,
    *,
    noise: NoiseModel = TRAJECTORY_NOISE,
    periods_yr: Sequence[float] = SEASONAL_PERIODS_YR,
    steps: Sequence[EpochLike] = (),
    postseismic: Sequence[Postseismic] = (),
    reference_epoch: EpochLike | None = None,
    max_steps: int = 5,
) -> StepSearch:
    """Search ``series`` for steps not in ``steps`` (module docstring); at most
    ``max_steps``. The other options are those of :func:`fit_trajectory`. Screen
    outliers first (:func:`~geodesy.timeseries.screen_outliers`): a lone wild record
    looks like a step and its return.

    Raises
    ------
    OptionError
        ``max_steps`` not a positive integer; and what :func:`fit_trajectory` raises.
    """
    if not (isinstance(max_steps, int) and max_steps > 0):
        raise OptionError(f"max_steps: expected a positive integer, got {max_steps!r}.")
    known = [parse_epoch(s) for s in steps]
    n = len(series)
    penalty = 4.0 * float(np.log(n))
    days = days_since_first(series.epochs)
    found: list[tuple[float, float]] = []

    def refit(epochs: list[float]) -> Trajectory:
        return fit_trajectory(
            series,
            noise=noise,
            periods_yr=periods_yr,
            steps=epochs,
            postseismic=postseismic,
            reference_epoch=reference_epoch,
        )

    fit = refit(known)
    for _ in range(max_steps):
        with one_blas_thread():  # as the fits run (see there)
            statistic = np.sum(
                [_scan(c, fit, series, days, k) for k, c in enumerate(fit.components)], axis=0
            )
        # statistic[i]: a step before record i; every segment keeps its records
        bounds = np.searchsorted(series.epochs, [*known, *(e for e, _ in found)])
        for b in (0, n, *bounds):
            statistic[max(0, b - MIN_RECORDS_EACH_SIDE + 1) : b + MIN_RECORDS_EACH_SIDE] = 0.0
        best = int(np.argmax(statistic))
        if not statistic[best] > penalty:
            break
        epoch = decimal_year(to_datetime(float(series.epochs[best])).date())  # its day, 00:00
        found.append((epoch, float(statistic[best])))
        fit = refit([*known, *(e for e, _ in found)])
    kept = []
    for epoch, stat in found:
        k = fit.components[0].names.index(f"step_{epoch:.4f}_m")
        size = np.array([c.parameters[k] for c in fit.components]) * 1e3
        sigma = np.array([c.sigmas[k] for c in fit.components]) * 1e3
        kept.append(FoundStep(epoch, stat, size, sigma))
    return StepSearch(tuple(kept), fit, penalty)


def _scan(
    c: ComponentFit, fit: Trajectory, series: TimeSeries, days: np.ndarray, k: int
) -> FloatArray:
    """``Delta`` (n,) of one component for a step before each record (0 where a step is
    already in the design or at the first record)."""
    X = fit.design(series.epochs)
    r = c.residuals_m
    if c.noise.model == "white":
        var = series.sigma_enu_m[:, k] ** 2
        var = var * float(np.sum(r**2 / var)) / (len(r) - X.shape[1])  # the variance factor
        W = np.column_stack([X, r]) / var[:, None]
        hh = np.cumsum((1.0 / var)[::-1])[::-1][1:]
    else:
        a, b = c.noise.variances_m2
        P = RecordPrecision.of(c.noise.kappa, a, b, days)
        W = P.solve(np.column_stack([X, r]))
        hh = P.step_quadratic(days)
    p = X.shape[1]
    normal = X.T @ W[:, :p]
    tails = np.cumsum(W[::-1], axis=0)[::-1][1:]  # sums over the records from i on, i >= 1
    q, hr = tails[:, :p], tails[:, p]
    denominator = hh - np.einsum("ip,pq,iq->i", q, np.linalg.inv(normal), q)
    out = np.zeros(len(r))
    ok = denominator > 1e-9 * hh  # a step already in the design leaves nothing to explain
    out[1:][ok] = hr[ok] ** 2 / denominator[ok]
    return out
