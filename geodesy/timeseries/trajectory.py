"""Trajectory model of a station: position, velocity, seasons, steps, post-seismic decay.

Per component (E, N, U), in metres, with ``t`` in years from ``reference_epoch``:

    y(t) = x0 + v t + sum_P [s_P sin(2 pi t / P) + c_P cos(2 pi t / P)]
           + sum_steps o_k H(t - t_k) + sum_post A_j f_j(t - t_j) H(t - t_j) + noise,

``f = log(1 + dt / tau)`` (``"log"``) or ``1 - exp(-dt / tau)`` (``"exp"``) for the
post-seismic terms with their given time constants (years). Noise models:

* ``"white"``: weighted least squares with the file's sigmas; the parameters'
  covariance scaled by the a-posteriori variance factor ``chi2 / dof``.
* ``"powerlaw+white"``: spectral index, power-law and white amplitudes estimated by
  maximum likelihood (the likelihood of the differences from the first record,
  :mod:`geodesy.timeseries.noise`), the trajectory by generalised least squares
  inside it; ``"flicker+white"`` and ``"randomwalk+white"`` fix the index at -1 and -2.

Epochs are put on the daily grid counted from the first record (the records of
daily solutions are one per day).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.special import expit, logit

from geodesy._typing import FloatArray
from geodesy.epochs import EpochLike, parse_epoch
from geodesy.exceptions import InputShapeError, OptionError
from geodesy.timeseries.maximise import INDEX_AXIS, SHARE_AXIS, concave_inverse, curvature, maximise
from geodesy.timeseries.model import (
    FIXED_INDEX,
    NOISE_MODELS,
    SEASONAL_PERIODS_YR,
    TRAJECTORY_NOISE,
    ComponentFit,
    NoiseEstimate,
    NoiseModel,
    Postseismic,
    Trajectory,
    design_matrix,
    parameter_names,
)
from geodesy.timeseries.noise import (
    GlsFit,
    component_likelihood,
    one_blas_thread,
    structure_function_start,
)
from geodesy.timeseries.series import ENU, TimeSeries, days_since_first
from geodesy.timeseries.toeplitz import DAY_YR

MIN_RECORDS = 10


likelihood = component_likelihood
"""The likelihood the noise estimation maximises (the fast exact one; the tests swap in
:func:`geodesy.timeseries.noise.dense_log_likelihood` to compare whole fits)."""


def fit_trajectory(
    series: TimeSeries,
    *,
    noise: NoiseModel = TRAJECTORY_NOISE,
    periods_yr: Sequence[float] = SEASONAL_PERIODS_YR,
    steps: Sequence[EpochLike] = (),
    postseismic: Sequence[Postseismic] = (),
    reference_epoch: EpochLike | None = None,
) -> Trajectory:
    """Fit the trajectory of each component of ``series`` with the noise model ``noise``.

    Parameters
    ----------
    series : TimeSeries
    noise : {"white", "powerlaw+white", "flicker+white", "randomwalk+white"}
    periods_yr : sequence of float
        Periods of the seasonal terms, years (annual and semi-annual by default).
    steps : sequence of epochs
        Epochs of the offsets (equipment changes, earthquakes).
    postseismic : sequence of Postseismic
    reference_epoch : epoch, optional
        Epoch of the position parameter (default: the middle of the series).

    Raises
    ------
    OptionError
        Unknown noise model, a non-positive period or time constant.
    InputShapeError
        Fewer than 10 records, or more parameters than the records determine.

    See Also
    --------
    geodesy.timeseries.read_series
        A series from its file.
    geodesy.timeseries.midas_velocity
        A robust velocity without a noise model.
    """
    if noise not in NOISE_MODELS:
        raise OptionError(f"noise: expected one of {NOISE_MODELS}, got {noise!r}.")
    if any(not P > 0 for P in periods_yr) or any(not p.tau_yr > 0 for p in postseismic):
        raise OptionError(
            "periods_yr and the post-seismic time constants must be positive (years)."
        )
    if len(series) < MIN_RECORDS:
        raise InputShapeError(
            f"fit_trajectory: {series.station} has {len(series)} records; at least "
            f"{MIN_RECORDS} are needed."
        )
    t = series.epochs
    t_ref = 0.5 * (t[0] + t[-1]) if reference_epoch is None else parse_epoch(reference_epoch)
    step_epochs = tuple(sorted(parse_epoch(s) for s in steps))
    X = design_matrix(t, t_ref, periods_yr, step_epochs, postseismic)
    names = parameter_names(periods_yr, step_epochs, postseismic)
    if np.linalg.matrix_rank(X) < X.shape[1]:
        raise InputShapeError(
            f"fit_trajectory: {series.station}: the {X.shape[1]} parameters are not determined by "
            f"the records (a step outside the series, or a period longer than it?)."
        )
    days = days_since_first(t)
    notes = list(series.notes)
    if np.any(np.diff(days) == 0):
        raise InputShapeError(f"fit_trajectory: {series.station} has two records on one day.")
    fits = []
    with one_blas_thread():
        for k, comp in enumerate(ENU):
            y = series.enu_m[:, k]
            if noise == "white":
                fits.append(_white(comp, names, X, y, series.sigma_enu_m[:, k]))
            else:
                fits.append(_correlated(comp, names, X, y, days, noise))
    return Trajectory(
        series.station,
        t_ref,
        tuple(float(P) for P in periods_yr),
        step_epochs,
        tuple(postseismic),
        (fits[0], fits[1], fits[2]),
        t,
        noise,
        tuple(notes),
    )


def _white(
    comp: str, names: tuple[str, ...], X: FloatArray, y: FloatArray, sigma: FloatArray
) -> ComponentFit:
    w = 1.0 / sigma
    Xw, yw = X * w[:, None], y * w
    beta = np.asarray(np.linalg.lstsq(Xw, yw, rcond=None)[0], dtype=np.float64)
    r = yw - Xw @ beta
    dof = len(y) - X.shape[1]
    factor = float(r @ r) / dof
    cov = factor * np.linalg.inv(Xw.T @ Xw)
    ll = -0.5 * (
        len(y) * np.log(2 * np.pi * factor) + 2 * np.sum(np.log(sigma)) + float(r @ r) / factor
    )
    white = float(np.sqrt(factor) * np.median(sigma) * 1e3)
    noise = NoiseEstimate("white", 0.0, 0.0, white)
    return ComponentFit(comp, names, beta, cov, noise, ll, y - X @ beta, float(dof))


def _correlated(
    comp: str, names: tuple[str, ...], X: FloatArray, y: FloatArray, days: np.ndarray, model: str
) -> ComponentFit:
    """ML noise and GLS trajectory on the differences from the first record."""
    z, Z = y[1:] - y[0], X[1:, 1:] - X[0, 1:]  # the intercept cancels
    observed = days[1:]

    fits: dict[tuple[float, float], GlsFit] = {}  # the search's evaluations, by parameters

    def fit(kappa: float, fraction: float) -> GlsFit:
        if (kappa, fraction) not in fits:
            fits[kappa, fraction] = likelihood(kappa, fraction, observed, Z, z)
        return fits[kappa, fraction]

    fixed = FIXED_INDEX.get(model)
    ols = y - X @ np.linalg.lstsq(X, y, rcond=None)[0]
    kappa0, share0 = structure_function_start(days - days[0], ols, fixed)
    u0 = float(np.clip(logit(share0), -8.0, 8.0))

    def noise_of(x: FloatArray) -> tuple[float, float]:
        """(kappa, fraction) of the searched parameters: (kappa, logit f) or (logit f,)."""
        return (float(x[0]), float(expit(x[1]))) if fixed is None else (fixed, float(expit(x[0])))

    def loglik(x: FloatArray) -> float:
        return fit(*noise_of(x)).log_likelihood

    axes = (INDEX_AXIS, SHARE_AXIS) if fixed is None else (SHARE_AXIS,)
    x, fx, g = maximise(loglik, np.array([kappa0, u0] if fixed is None else [u0]), axes)
    H = curvature(loglik, x, fx, g, axes)
    kappa, fraction = noise_of(x)
    beta, cov = _with_level(fit(kappa, fraction), fraction, X, y)
    # a parameter held on its bound (no white noise, say) is not estimated: its row out
    inside = np.array([a.lower + a.h < v < a.upper - a.h for a, v in zip(axes, x, strict=True)])
    theta_cov = concave_inverse(H, inside)
    velocity_dof = float("inf")
    if theta_cov is not None:
        # The curvature's points x + h e_i give the estimates' sensitivity to the noise
        # parameters (no evaluation more). Kackar & Harville (1984): the spread of the GLS
        # estimate with estimated noise adds J Cov(theta) J^T to its plug-in covariance.
        # Satterthwaite: the plug-in velocity variance V itself is uncertain, Var(log V)
        # = grad^T Cov(theta) grad, worth the degrees of freedom 2 / Var(log V) of a
        # chi-square; the velocity's 95 % interval takes Student's t with them.
        shifted = [
            _with_level(fit(*noise_of(x + e)), noise_of(x + e)[1], X, y)
            for e in np.diag([a.h for a in axes])
        ]
        h = np.array([a.h for a in axes])
        J = np.column_stack([b - beta for b, _ in shifted]) / h
        grad = np.array([np.log(c[1, 1] / cov[1, 1]) for _, c in shifted]) / h
        spread = float(grad @ theta_cov @ grad)
        if spread > 0:
            velocity_dof = 2.0 / spread
        cov = cov + J @ theta_cov @ J.T
    kappa_sigma = 0.0
    if fixed is None:  # NaN: no curvature, or the index on a bound
        known = theta_cov is not None and inside[0]
        kappa_sigma = (
            float(np.sqrt(theta_cov[0, 0])) if theta_cov is not None and known else float("nan")
        )
    best = fit(kappa, fraction)
    s2 = best.scale_m2
    amplitude = float(np.sqrt(s2 * fraction / DAY_YR ** (-kappa / 2.0)) * 1e3)
    white = float(np.sqrt(s2 * (1.0 - fraction)) * 1e3)
    noise = NoiseEstimate(model, kappa, amplitude, white, kappa_sigma)
    return ComponentFit(
        comp, names, beta, cov, noise, best.log_likelihood, y - X @ beta, velocity_dof
    )


def _with_level(
    fit: GlsFit, fraction: float, X: FloatArray, y: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The parameters (p,) with the intercept first, and their covariance (p, p), from the
    GLS of the differences ``fit`` (all parameters but the intercept).

    The power law is 0 at the first record, so ``y(0) = x0 + X_0 beta + w(0)``; ``z = y -
    y(0)`` holds ``-w(0)`` in every element, so ``E[w(0) | z] = -(1 - f) 1^T C~^-1 r_z``
    with ``r_z = z - Z beta``: ``x0 = y(0) - X_0 beta + (1 - f) g^T r_z``, ``g = C~^-1 1``.
    """
    p = X.shape[1] - 1
    s2 = fit.scale_m2
    cov_rest = s2 * fit.normal_inverse
    w = 1.0 - fraction
    J = -(X[0, 1:] + w * fit.ones[:p])  # d x0 / d beta
    x0 = y[0] + J @ fit.parameters + w * float(fit.ones[p])
    cov = np.zeros((p + 1, p + 1))
    cov[1:, 1:] = cov_rest
    cov[0, 1:] = cov[1:, 0] = J @ cov_rest
    # w(0) given z is independent of z (hence of beta): its conditional variance adds
    cov[0, 0] = float(J @ cov_rest @ J) + s2 * w * (1.0 - w * float(fit.ones[p + 1]))
    return np.concatenate([[x0], fit.parameters]), cov
