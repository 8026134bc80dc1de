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

import dataclasses
import functools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import scipy.stats
from scipy.special import expit, logit

from geodesy._typing import FloatArray
from geodesy.epochs import EpochLike, parse_epoch
from geodesy.exceptions import InputShapeError, OptionError
from geodesy.timeseries.noise import (
    DAY_YR,
    KAPPA_BOUNDS,
    GlsFit,
    RecordPrecision,
    component_likelihood,
    one_blas_thread,
    structure_function_start,
)
from geodesy.timeseries.prediction import conditional_powerlaw
from geodesy.timeseries.series import ENU, TimeSeries, days_since_first

NoiseModel = Literal["white", "powerlaw+white", "flicker+white", "randomwalk+white"]
NOISE_MODELS: tuple[NoiseModel, ...] = (
    "white",
    "powerlaw+white",
    "flicker+white",
    "randomwalk+white",
)
FIXED_INDEX = {"flicker+white": -1.0, "randomwalk+white": -2.0}
MIN_RECORDS = 10
likelihood = component_likelihood
"""The likelihood the noise estimation maximises (the fast exact one; the tests swap in
:func:`geodesy.timeseries.noise.dense_log_likelihood` to compare whole fits)."""


@dataclass(frozen=True)
class Postseismic:
    """A post-seismic decay term: epoch (decimal year), kind, time constant (years)."""

    epoch: float
    tau_yr: float
    kind: Literal["log", "exp"] = "log"


@dataclass(frozen=True)
class NoiseEstimate:
    """The noise of one component: spectral index and amplitudes.

    ``powerlaw_amplitude`` is in mm/yr^(-kappa/4) (Williams 2003), ``white_mm`` in mm.
    """

    model: str
    kappa: float
    powerlaw_amplitude: float
    white_mm: float
    kappa_sigma: float = 0.0
    """Standard deviation of ``kappa`` from the curvature of the profile likelihood
    (0 where the index is fixed)."""

    @property
    def variances_m2(self) -> tuple[float, float]:
        """``(a, b)``: the variance of one day's power-law increment and the white
        variance, m^2 (the parameters of :mod:`geodesy.timeseries.noise`)."""
        a = (self.powerlaw_amplitude * 1e-3) ** 2 * DAY_YR ** (-self.kappa / 2.0)
        return a, (self.white_mm * 1e-3) ** 2


@dataclass(frozen=True)
class ComponentFit:
    """The trajectory of one component: parameters (m, m/yr) and their covariance."""

    component: str
    names: tuple[str, ...]
    parameters: FloatArray
    covariance: FloatArray
    noise: NoiseEstimate
    log_likelihood: float
    residuals_m: FloatArray
    velocity_dof: float = float("inf")
    """Degrees of freedom of the velocity's variance: ``n - p`` under white noise (its
    variance factor is estimated), Satterthwaite's ``2 / Var(log V)`` under estimated
    correlated noise; the 95 % interval is Student's t with them."""

    @property
    def sigmas(self) -> FloatArray:
        return np.sqrt(np.diag(self.covariance))


@dataclass(frozen=True)
class Trajectory:
    """A fitted trajectory of a station (three components)."""

    station: str
    reference_epoch: float
    periods_yr: tuple[float, ...]
    steps: tuple[float, ...]
    postseismic: tuple[Postseismic, ...]
    components: tuple[ComponentFit, ComponentFit, ComponentFit]
    epochs: FloatArray
    noise_model: str
    notes: tuple[str, ...] = field(default=())

    @property
    def velocity_mm_per_yr(self) -> FloatArray:
        """E, N, U velocity (3,), mm/yr."""
        return np.array([c.parameters[1] for c in self.components]) * 1e3

    @property
    def velocity_sigma_mm_per_yr(self) -> FloatArray:
        """Standard deviations (3,) of :attr:`velocity_mm_per_yr`, mm/yr."""
        return np.array([c.sigmas[1] for c in self.components]) * 1e3

    @property
    def velocity_interval95_mm_per_yr(self) -> FloatArray:
        """Half-widths (3,) of the 95 % intervals of :attr:`velocity_mm_per_yr`, mm/yr:
        Student's t with :attr:`ComponentFit.velocity_dof` times the sigma (1.96 sigma
        when the noise is known, a little more when it is estimated)."""
        dof = np.array([c.velocity_dof for c in self.components])
        return scipy.stats.t.ppf(0.975, dof) * self.velocity_sigma_mm_per_yr

    @property
    def n_parameters(self) -> int:
        """Trajectory parameters of one component plus its noise parameters."""
        noise = {"white": 0, "powerlaw+white": 3, "flicker+white": 2, "randomwalk+white": 2}
        return len(self.components[0].names) + noise[self.noise_model]

    @property
    def log_likelihood(self) -> float:
        return float(sum(c.log_likelihood for c in self.components))

    @property
    def aic(self) -> float:
        return 2 * 3 * self.n_parameters - 2 * self.log_likelihood

    @property
    def bic(self) -> float:
        n = len(self.epochs)
        return 3 * self.n_parameters * np.log(n) - 2 * self.log_likelihood

    def design(self, epochs: FloatArray) -> FloatArray:
        """The design matrix (n, p) of :attr:`ComponentFit.names` at ``epochs``."""
        return design_matrix(
            np.asarray(epochs, dtype=float),
            self.reference_epoch,
            self.periods_yr,
            self.steps,
            self.postseismic,
        )

    def predict(self, epochs: Sequence[EpochLike] | FloatArray) -> tuple[FloatArray, FloatArray]:
        """Where the station is expected at ``epochs``, past or future: E, N, U positions
        (n, 3), m, in the series' frame of displacements, and their prediction
        covariance (n, 3, 3), m^2 (components independent).

        Under ``"white"`` noise this is the trajectory with its parameters' covariance.
        Under power-law noise the records also tell where the power law has wandered:
        the prediction adds its conditional expectation and the covariance its
        conditional variance, which grows away from the records
        (:mod:`geodesy.timeseries.prediction`). The white noise of a new record is not
        included: compare a record with the prediction by adding its own covariance.
        """
        t = np.array([parse_epoch(e) for e in np.atleast_1d(np.asarray(epochs, dtype=object))])
        A = self.design(t)
        X = self.design(self.epochs)
        days = days_since_first(self.epochs)
        target_days = days_since_first(np.concatenate([self.epochs[:1], t]))[1:]
        pos = np.empty((len(t), 3))
        cov = np.zeros((len(t), 3, 3))
        for k, c in enumerate(self.components):
            pos[:, k] = A @ c.parameters
            if c.noise.model == "white":
                cov[:, k, k] = np.einsum("ni,ij,nj->n", A, c.covariance, A)
                continue
            a, b = c.noise.variances_m2
            with one_blas_thread():  # as the fit runs (see there)
                mean, variance = conditional_powerlaw(
                    c.noise.kappa, a, b, days, c.residuals_m, X, c.covariance, target_days, A,
                    self._precisions[k],
                )  # fmt: skip
            pos[:, k] += mean
            cov[:, k, k] = variance
        return pos, cov

    @functools.cached_property
    def _precisions(self) -> tuple[RecordPrecision | None, ...]:
        """``Cov(y)^-1`` of each component's records under its noise (None: white), kept:
        every prediction of this trajectory needs the same ones."""
        days = days_since_first(self.epochs)
        return tuple(
            None
            if c.noise.model == "white"
            else RecordPrecision.of(c.noise.kappa, *c.noise.variances_m2, days)
            for c in self.components
        )

    def as_dict(self) -> dict[str, Any]:
        """The trajectory as JSON-ready values (lists, floats; a non-finite degrees of
        freedom or index sigma as None, which strict JSON has no number for);
        :meth:`from_dict` reads it back, predictions included, digit for digit."""
        return {
            "station": self.station,
            "reference_epoch": self.reference_epoch,
            "periods_yr": list(self.periods_yr),
            "steps": list(self.steps),
            "postseismic": [dataclasses.asdict(p) for p in self.postseismic],
            "epochs": self.epochs.tolist(),
            "noise_model": self.noise_model,
            "notes": list(self.notes),
            "components": [
                {
                    "component": c.component,
                    "names": list(c.names),
                    "parameters": c.parameters.tolist(),
                    "covariance": c.covariance.tolist(),
                    "noise": {
                        **dataclasses.asdict(c.noise),
                        "kappa_sigma": _finite(c.noise.kappa_sigma),
                    },
                    "log_likelihood": c.log_likelihood,
                    "residuals_m": c.residuals_m.tolist(),
                    "velocity_dof": _finite(c.velocity_dof),
                }
                for c in self.components
            ],
        }

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> Trajectory:
        """The trajectory :meth:`as_dict` gave."""
        comps = [
            ComponentFit(
                c["component"],
                tuple(c["names"]),
                np.array(c["parameters"], dtype=float),
                np.array(c["covariance"], dtype=float),
                NoiseEstimate(**{**c["noise"], "kappa_sigma": _number(c["noise"]["kappa_sigma"])}),
                float(c["log_likelihood"]),
                np.array(c["residuals_m"], dtype=float),
                _number(c["velocity_dof"], float("inf")),
            )
            for c in values["components"]
        ]
        return cls(
            values["station"],
            float(values["reference_epoch"]),
            tuple(values["periods_yr"]),
            tuple(values["steps"]),
            tuple(Postseismic(**p) for p in values["postseismic"]),
            (comps[0], comps[1], comps[2]),
            np.array(values["epochs"], dtype=float),
            values["noise_model"],
            tuple(values["notes"]),
        )


def _finite(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def _number(x: float | None, missing: float = float("nan")) -> float:
    return missing if x is None else float(x)


def design_matrix(
    t: FloatArray,
    reference_epoch: float,
    periods_yr: Sequence[float],
    steps: Sequence[float],
    postseismic: Sequence[Postseismic],
) -> FloatArray:
    """Columns: 1, t - t_ref (years), sin/cos of each period, steps, post-seismic terms."""
    dt = t - reference_epoch
    cols = [np.ones_like(t), dt]
    for P in periods_yr:
        w = 2 * np.pi * (t - reference_epoch) / P
        cols += [np.sin(w), np.cos(w)]
    cols += [(t >= s).astype(float) for s in steps]
    for p in postseismic:
        after = np.clip(t - p.epoch, 0.0, None)
        cols.append(np.log1p(after / p.tau_yr) if p.kind == "log" else -np.expm1(-after / p.tau_yr))
    return np.column_stack(cols)


def parameter_names(
    periods_yr: Sequence[float], steps: Sequence[float], postseismic: Sequence[Postseismic]
) -> tuple[str, ...]:
    names = ["position_m", "velocity_m_per_yr"]
    for P in periods_yr:
        names += [f"sin_{P:g}yr_m", f"cos_{P:g}yr_m"]
    names += [f"step_{s:.4f}_m" for s in steps]
    names += [f"{p.kind}_{p.epoch:.4f}_tau{p.tau_yr:g}yr_m" for p in postseismic]
    return tuple(names)


def fit_trajectory(
    series: TimeSeries,
    *,
    noise: NoiseModel = "powerlaw+white",
    periods_yr: Sequence[float] = (1.0, 0.5),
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

    axes = (_INDEX, _SHARE) if fixed is None else (_SHARE,)
    x, fx, g = _maximise(loglik, np.array([kappa0, u0] if fixed is None else [u0]), axes)
    H = _curvature(loglik, x, fx, g, axes)
    kappa, fraction = noise_of(x)
    beta, cov = _with_level(fit(kappa, fraction), fraction, X, y)
    # a parameter held on its bound (no white noise, say) is not estimated: its row out
    inside = np.array([a.lower + a.h < v < a.upper - a.h for a, v in zip(axes, x, strict=True)])
    theta_cov = _concave_inverse(H, inside)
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


@dataclass(frozen=True)
class _Axis:
    """A searched parameter: the stencil's step, bounds, the forward-gradient step
    (about the resolution the parameter needs), the largest step of the search, and
    beyond which |value| its bound is tried when the gradient points there (None: never)."""

    h: float
    lower: float
    upper: float
    tol: float
    largest: float
    probe: float | None = None


_INDEX = _Axis(0.02, *KAPPA_BOUNDS, tol=1e-3, largest=0.5)
# The logit of the power law's share. Towards a bound (no white noise, or no power law)
# the log-likelihood approaches its limit like exp(-|u|): Newton's steps stay near 1 and
# would creep for ten iterations, so past |u| = 3 the bound itself is tried.
_SHARE = _Axis(0.05, -12.0, 12.0, tol=2.5e-3, largest=2.0, probe=3.0)


def _maximise(
    f: Callable[[FloatArray], float],
    x: FloatArray,
    axes: Sequence[_Axis],
    max_iter: int = 30,
) -> tuple[FloatArray, float, FloatArray]:
    """Maximise ``f`` over a box by a quasi-Newton method: the point, ``f`` and the
    gradient there.

    The log-likelihood of the noise parameters is close to quadratic near its maximum
    and each evaluation costs O(N^2), so evaluations are what to save: one
    finite-difference stencil at the start gives the Hessian (central second
    differences, forward cross terms), each later point only a forward gradient (n
    evaluations) and a symmetric-rank-one update of the Hessian (the search's model, not
    the curvature to report: see :func:`_curvature`).
    A Hessian that is not negative definite has its eigenvalues mirrored (a modified
    Newton step); steps are shortened to ``largest`` and to the box and halved until ``f``
    does not decrease. It stops when the quadratic model promises less than
    :data:`LIKELIHOOD_TOL`: the parameters are then within a few percent of a sigma of
    the maximum. About 12 evaluations for two parameters from the usual start.
    """
    h, tol, largest = (np.array([getattr(a, k) for a in axes]) for k in ("h", "tol", "largest"))
    lo = np.array([a.lower for a in axes]) + h  # the stencil stays inside the box
    hi = np.array([a.upper for a in axes]) - h
    x = np.clip(x, lo, hi)
    fx = f(x)
    g, H = _stencil(f, x, fx, h)

    def gradient(x: FloatArray, fx: float, H: FloatArray) -> FloatArray:
        # forward differences less their leading error (H_ii t / 2), so that on a quadratic
        # the gradients are exact and the rank-one updates leave an exact Hessian alone
        g = np.array([(f(x + e) - fx) / e[i] for i, e in enumerate(np.diag(tol))])
        return g - 0.5 * np.diag(H) * tol

    for _ in range(max_iter):
        lam, V = np.linalg.eigh(H)
        lam = -np.maximum(np.abs(lam), 1e-8 * max(1.0, float(np.abs(lam).max())))
        H_mod = (V * lam) @ V.T
        # at a bound the gradient points out of the box: Newton in the other coordinates
        held = ((x >= hi) & (g > 0)) | ((x <= lo) & (g < 0))
        free = ~held
        step = np.zeros_like(x)
        if free.any():  # an ascent direction: -H_mod is positive definite
            step[free] = np.linalg.solve(-H_mod[np.ix_(free, free)], g[free])
        room = np.where(step > 0, hi - x, x - lo)  # shortened as a whole, not clipped: the
        moving = step != 0  # direction is what makes it an ascent
        if moving.any():
            step *= min(
                1.0, float(np.min(np.minimum(largest, room)[moving] / np.abs(step[moving])))
            )
        if g @ step + 0.5 * step @ H @ step < LIKELIHOOD_TOL:
            break
        for _ in range(10):
            trial = np.clip(x + step, lo, hi)  # only rounding is clipped: on a bound exactly
            f_new = f(trial)
            if f_new >= fx:
                break
            step = step / 2
        else:
            break  # no ascent along the step: x is the maximum to f's resolution
        step, x, fx = trial - x, trial, f_new
        g_new = gradient(x, fx, H)
        r = (g_new - g) - H @ step  # symmetric rank one: H step = the gradient's change
        if abs(r @ step) > 1e-8 * np.linalg.norm(r) * np.linalg.norm(step):
            H = H + np.outer(r, r) / (r @ step)
        g = g_new
        for i, bound in _probes(axes, x, g, lo, hi):
            edge = x.copy()
            edge[i] = bound
            f_edge = f(edge)
            if f_edge >= fx:
                x, fx = edge, f_edge
                g = gradient(x, fx, H)
    return x, fx, g


def _probes(
    axes: Sequence[_Axis], x: FloatArray, g: FloatArray, lo: FloatArray, hi: FloatArray
) -> list[tuple[int, float]]:
    """The coordinates past their axis' probe whose gradient points at the bound they are
    not yet on, with that bound."""
    out = []
    for i, a in enumerate(axes):
        if a.probe is None:
            continue
        if x[i] > a.probe and g[i] > 0 and x[i] < hi[i]:
            out.append((i, float(hi[i])))
        elif x[i] < -a.probe and g[i] < 0 and x[i] > lo[i]:
            out.append((i, float(lo[i])))
    return out


def _curvature(
    f: Callable[[FloatArray], float],
    x: FloatArray,
    fx: float,
    g: FloatArray,
    axes: Sequence[_Axis],
) -> FloatArray:
    """The Hessian of ``f`` at the maximum ``x`` (value ``fx``, gradient ``g``) from
    ``n (n + 1) / 2`` evaluations: one-sided second differences with the stencil's steps
    (the gradient is known) and forward cross terms."""
    h = np.array([a.h for a in axes])
    plus = np.array([f(x + e) for e in np.diag(h)])
    return _cross_terms(f, x, fx, h, plus, 2.0 * (plus - fx - g * h) / h**2)


LIKELIHOOD_TOL = 1e-3
"""The search stops when its model promises less gain in log-likelihood than this."""


def _stencil(
    f: Callable[[FloatArray], float], x: FloatArray, fx: float, h: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Gradient and Hessian of ``f`` at ``x`` from central differences (steps ``h``) and
    forward ones for the cross terms."""
    E = np.diag(h)
    plus = np.array([f(x + e) for e in E])
    minus = np.array([f(x - e) for e in E])
    g = (plus - minus) / (2 * h)
    return g, _cross_terms(f, x, fx, h, plus, (plus - 2 * fx + minus) / h**2)


def _cross_terms(
    f: Callable[[FloatArray], float],
    x: FloatArray,
    fx: float,
    h: FloatArray,
    plus: FloatArray,
    diagonal: FloatArray,
) -> FloatArray:
    """The Hessian with ``diagonal`` and forward-difference cross terms, from ``f`` at
    ``x``, at ``x + h_i e_i`` (``plus``) and at ``x + h_i e_i + h_j e_j``."""
    E = np.diag(h)
    H = np.diag(diagonal)
    for i in range(len(x)):
        for j in range(i + 1, len(x)):
            H[i, j] = H[j, i] = (f(x + E[i] + E[j]) - plus[i] - plus[j] + fx) / (h[i] * h[j])
    return H


def _concave_inverse(H: FloatArray, free: np.ndarray) -> FloatArray | None:
    """The covariance of maximum-likelihood estimates from the Hessian ``H`` of the
    log-likelihood: ``(-H)^-1`` over the ``free`` parameters, zero rows and columns for
    those on a bound; ``None`` where it is not concave or nothing is free."""
    sub = H[np.ix_(free, free)]
    if not free.any() or not np.all(np.linalg.eigvalsh(sub) < 0):
        return None
    out = np.zeros_like(H)
    out[np.ix_(free, free)] = np.linalg.inv(-sub)
    return out


OUTLIER_IQR_FACTOR = 3.0
"""Residuals beyond this many interquartile ranges outside the quartiles are outliers."""


def screen_outliers(
    series: TimeSeries,
    *,
    factor: float = OUTLIER_IQR_FACTOR,
    periods_yr: Sequence[float] = (1.0, 0.5),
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
