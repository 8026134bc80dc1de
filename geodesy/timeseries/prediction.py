"""Where a station is expected at any epoch under power-law plus white noise.

The records of one component are ``y = X beta + p + w`` (:mod:`geodesy.timeseries.noise`:
``p`` the power law, 0 at the first record, ``w`` white). The station's position at an
epoch ``t*`` is ``X* beta + p(t*)``: the trajectory plus the wander of the power law,
which the records before and after ``t*`` inform. Its best linear unbiased prediction
(universal kriging; Goldberger 1962) is

    s* = X* beta^ + c*^T S^-1 r,     c* = Cov(y, p(t*)),  S = Cov(y),  r = y - X beta^,

and its error variance

    Var(p*) - c*^T S^-1 c* + (X* - c*^T S^-1 X) Cov(beta^) (X* - c*^T S^-1 X)^T.

``Cov(p(s), p(t)) = a [V(|s|) + V(|t|) - V(|t - s|)] / 2`` (stationary increments,
``p(0) = 0``), ``V(m)`` the variance of the sum of ``m`` unit-scale increments. The
white noise of a new record is not in the prediction: a record to compare with it
brings its own covariance. ``S^-1`` is applied by
:class:`~geodesy.timeseries.noise.RecordPrecision` (the fast precision of the
differences from the first record and a block inverse), so a prediction costs one
Durbin-Levinson recursion and FFT solves, no n x n matrix.
"""

from __future__ import annotations

import numpy as np

from geodesy._typing import FloatArray
from geodesy.timeseries.noise import RecordPrecision
from geodesy.timeseries.toeplitz import summed_increment_variance


def conditional_powerlaw(
    kappa: float,
    a_m2: float,
    b_m2: float,
    days: np.ndarray,
    residuals_m: FloatArray,
    X: FloatArray,
    cov_beta: FloatArray,
    target_days: np.ndarray,
    target_X: FloatArray,
    precision: RecordPrecision | None = None,
) -> tuple[FloatArray, FloatArray]:
    """The prediction ``s* - X* beta^`` (q,), m, and its error variance (q,), m^2.

    Parameters
    ----------
    kappa, a_m2, b_m2 : float
        Spectral index, power-law variance scale (m^2, of one day's increment) and white
        variance (m^2) of the component.
    days : (n,) int
        Days of the records since the first (0 first, increasing).
    residuals_m : (n,) float
        ``y - X beta^``.
    X : (n, p) float
        The design of the records; ``cov_beta`` (p, p) the parameters' covariance.
    target_days : (q,) int
        Days of the target epochs since the first record (any sign).
    target_X : (q, p) float
        The design at the targets.
    precision : RecordPrecision, optional
        ``Cov(y)^-1`` of these records and noise parameters, if the caller keeps it (it
        depends on the records only: a monitoring network predicts the same training
        records at every new epoch).
    """
    lags = np.abs(days[:, None] - target_days[None, :])
    extent = int(max(days.max(), np.abs(target_days).max(), lags.max()))
    V = summed_increment_variance(kappa, extent)
    c_star = 0.5 * a_m2 * (V[days][:, None] + V[np.abs(target_days)][None, :] - V[lags])
    P = RecordPrecision.of(kappa, a_m2, b_m2, days) if precision is None else precision
    solved = P.solve(np.column_stack([c_star, residuals_m]))
    W, weights = solved[:, :-1], solved[:, -1]
    mean = c_star.T @ weights
    G = target_X - W.T @ X
    variance = (
        a_m2 * V[np.abs(target_days)]
        - np.einsum("nq,nq->q", c_star, W)
        + np.einsum("qi,ij,qj->q", G, cov_beta, G)
    )
    return mean, np.maximum(variance, 0.0)
