"""Power-law plus white noise of a daily series with gaps: exact likelihood in O(N^2).

The model of one component's noise, on the daily grid ``g = 0, 1, ..., N`` counted
from the first record (``g = 0``):

    nu(g) = p(g) + w(g),   p(0) = 0,   p(g) - p(g - 1) = delta(g),

``w`` white with variance ``b`` (m^2) and ``delta`` the stationary fractionally
integrated noise of order ``d' = -kappa / 2 - 1`` with variance scale ``a`` (m^2):
the increments of power-law noise of spectral index ``kappa`` (``kappa = -1``
flicker, ``-2`` random walk, ``0`` white; any ``-3 < kappa < 1``). Its amplitude
follows Williams (2003): ``a = sigma_pl^2 * dT^(-kappa / 2)``, ``dT`` one day in
years, ``sigma_pl`` in m/yr^(-kappa/4). The autocovariance of ``delta`` is that of
ARFIMA(0, d', 0) (Hosking 1981): ``gamma(0) = Gamma(1 - 2d') / Gamma(1 - d')^2``,
``gamma(h) = gamma(h - 1) (h - 1 + d') / (h - d')``; for ``kappa = -2`` it is white
(a random walk), for ``kappa = 0`` the difference of white noise.

The noise is taken to have run before the first record (stationary increments),
not to start there as in Williams' filter; the trajectory's intercept absorbs the
level, so the likelihood is the restricted one (REML, :func:`_restricted`) of the
differences ``z(g) = y(g) - y(0)``, whose
covariance is ``L T L^T`` with ``L`` the cumulative sum and ``T`` the Toeplitz
covariance of the increments of ``p + w`` (``a gamma(h)`` plus ``b`` times the
second difference ``[2, -1, 0, ...]``). Hence

* ``Cov(z)^-1 = D^T T^-1 D`` with ``D`` the first difference, and ``T^-1`` applied by
  the Gohberg-Semencul formula from ``T^-1 e_1`` with four FFT convolutions, and
  ``log det Cov(z) = log det T`` from the Durbin-Levinson recursion (O(N^2), no
  N x N matrix);
* the days without a record (``M``) are removed exactly as Bos et al. (2013) do:
  for the observed days ``O``, ``Cov(z)_OO^-1 = P_OO - P_OM P_MM^-1 P_MO`` and
  ``det Cov(z)_OO = det Cov(z) det P_MM`` with ``P = Cov(z)^-1``, so a series with
  ``m`` missing days costs O(N^2 + m N log N + m^3) per likelihood, not O(n^3).

:func:`dense_log_likelihood` computes the same likelihood with the full n x n
covariance and a Cholesky factorisation (the independent check and the baseline of
``benchmarks/bench_timeseries.py``).
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from dataclasses import dataclass

import numpy as np
import scipy.fft
import scipy.linalg
import scipy.optimize
from threadpoolctl import ThreadpoolController

from geodesy._typing import FloatArray
from geodesy.timeseries.toeplitz import (
    DAY_YR,
    KAPPA_BOUNDS,
    ToeplitzInverse,
    increment_autocovariance,
    increment_covariance_column,
    summed_increment_variance,
)

_THREADPOOLS = ThreadpoolController()


def one_blas_thread() -> AbstractContextManager[object]:
    """A context in which BLAS runs on one thread: the likelihood's matrix products are
    small, and the worker threads OpenBLAS leaves spinning after them (numpy and scipy
    each load their own) halve the speed of the sequential Durbin-Levinson recursion that
    follows on a 2-core machine (89 against 45 ms an evaluation, measured). Parallelism
    belongs to the stations (``geodesy series velocity --scheduler``)."""
    return _THREADPOOLS.limit(limits=1, user_api="blas")


@dataclass(frozen=True)
class GappedPrecision:
    """``Cov(z)_OO^-1`` and ``log det Cov(z)_OO`` of the observed days, per unit scale.

    ``observed`` are the grid days 1..N that have a record (day 0, the first record,
    defines ``z``); ``T`` the increments' Toeplitz covariance of the N days.
    """

    inverse: ToeplitzInverse
    observed: np.ndarray  # (k,) int, grid days - 1 (rows of the N-grid)
    missing: np.ndarray  # (m,) int
    rows: tuple[FloatArray, FloatArray]  # (A^T D e_j)^T, (B^T D e_j)^T (m, N), j missing
    p_mm_factor: tuple[FloatArray, bool] | None
    logdet: float

    @classmethod
    def of(cls, c: FloatArray, observed: np.ndarray) -> GappedPrecision:
        inv = ToeplitzInverse.of(c)
        n = len(c)
        missing = np.setdiff1d(np.arange(n), observed)
        logdet = inv.logdet
        u1, u2 = inv.differenced_rows(missing)
        factor = None
        if missing.size:
            # P_MM = (D E_M)^T T^-1 (D E_M) = (U1 U1^T - U2 U2^T) / x0: the rows are read
            # off x and b directly, one matrix product (no FFT)
            p_mm = (u1 @ u1.T - u2 @ u2.T) / inv.x0
            factor = scipy.linalg.cho_factor(p_mm, lower=True)
            logdet += 2.0 * float(np.sum(np.log(np.diag(factor[0]))))
        return cls(inv, observed, missing, (u1, u2), factor, logdet)

    def _transposed_products(self, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``A^T D u~`` and ``B^T D u~`` as rows (q, N), ``u~`` = ``u`` (k, q) put on the
        N-grid with zeros on the missing days."""
        full = np.zeros((u.shape[1], self.inverse.n))
        full[:, self.observed] = u.T
        full[:, 1:] -= full[:, :-1].copy()  # D: day g minus day g - 1
        return self.inverse.transposed_products(full)

    def gram(self, u: FloatArray) -> FloatArray:
        """``u^T Cov~(z)_OO^-1 u`` (q, q) for ``u`` (k, q) on the observed days.

        ``u^T P_OO u`` is ``(|A^T D u~|^2 - |B^T D u~|^2) / x0`` (Gohberg-Semencul) and the
        missing days take off ``s^T P_MM^-1 s`` with ``s = (P u~)_M``, whose rows are the
        products of :attr:`rows` with the same two vectors: one FFT of ``u`` in all.
        """
        a, b = self._transposed_products(u)
        x0 = self.inverse.x0
        g = (a @ a.T - b @ b.T) / x0
        if self.p_mm_factor is not None:
            s = (self.rows[0] @ a.T - self.rows[1] @ b.T) / x0
            g -= s.T @ scipy.linalg.cho_solve(self.p_mm_factor, s)
        return 0.5 * (g + g.T)

    def step_quadratic(self) -> FloatArray:
        """``h_g^T Cov~(z)_OO^-1 h_g`` (N,) for the step ``h_g`` (1 on the observed days from
        grid day g = 1..N on, element g - 1): on the full grid ``D h_g = e_g``, so it is
        ``(T^-1)_gg`` (Gohberg-Semencul: cumulative sums of ``x^2 - b^2``) less
        ``q^T P_MM^-1 q`` with ``q = (P h_g)_M``, column g of the missing rows of
        ``D^T T^-1`` (:attr:`rows` times ``A`` and ``B``). The step's values on the
        missing days do not matter: the Schur complement takes them out."""
        inv = self.inverse
        out = (np.cumsum(inv.x**2) - np.cumsum(inv.b**2)) / inv.x0
        if self.p_mm_factor is not None:
            Q = (inv._lower(inv.fa, self.rows[0]) - inv._lower(inv.fb, self.rows[1])) / inv.x0
            out = out - np.einsum("mg,mg->g", Q, scipy.linalg.cho_solve(self.p_mm_factor, Q))
        return out

    def _precision_rows(self, v: FloatArray) -> FloatArray:
        """``P v = D^T T^-1 D v`` for the rows of ``v`` (q, N) on the N-grid."""
        d = v.copy()
        d[:, 1:] -= v[:, :-1]
        t = self.inverse.solve_rows(d)
        out = t.copy()
        out[:, :-1] -= t[:, 1:]
        return out

    def solve(self, u: FloatArray) -> FloatArray:
        """``Cov~(z)_OO^-1 u`` (k, q) for ``u`` (k, q) on the observed days: ``P_OO u`` less
        ``P_OM P_MM^-1 (P u~)_M`` (two applications of ``P``, eight FFTs of ``u``)."""
        full = np.zeros((u.shape[1], self.inverse.n))
        full[:, self.observed] = u.T
        pu = self._precision_rows(full)
        out = pu[:, self.observed]
        if self.p_mm_factor is not None:
            w = np.zeros_like(full)
            w[:, self.missing] = scipy.linalg.cho_solve(self.p_mm_factor, pu[:, self.missing].T).T
            out = out - self._precision_rows(w)[:, self.observed]
        return np.ascontiguousarray(out.T)


@dataclass(frozen=True)
class DensePrecision:
    """:class:`GappedPrecision` of records far apart on their grid (weekly epochs, say),
    from the dense covariance of the observed days and its Cholesky factor: ``k`` records
    on ``N`` days cost O(k^3) here against O(N^2 + m^2 N) for ``m = N - k`` missing days
    there, so few records on a long grid go here (:func:`observed_precision`).

    ``Cov~(z)_ij = f [V(i) + V(j) - V(|i - j|)] / 2 + (1 - f)(1 + delta_ij)`` for grid
    days ``i, j`` (the power law's increments summed from day 0, and the white noise of
    day ``i`` less that of day 0), per unit scale.
    """

    factor: tuple[FloatArray, bool]
    observed: np.ndarray  # (k,) int, grid days - 1
    n: int  # the grid's days N
    logdet: float

    @classmethod
    def of(cls, kappa: float, fraction: float, observed: np.ndarray) -> DensePrecision:
        days = observed + 1
        V = summed_increment_variance(kappa, int(days[-1]))
        C = (
            0.5
            * fraction
            * (V[days][:, None] + V[days][None, :] - V[np.abs(np.subtract.outer(days, days))])
        )
        C += (1.0 - fraction) * (1.0 + np.eye(len(days)))
        factor = scipy.linalg.cho_factor(C, lower=True)
        logdet = 2.0 * float(np.sum(np.log(np.diag(factor[0]))))
        return cls(factor, observed, int(days[-1]), logdet)

    def gram(self, u: FloatArray) -> FloatArray:
        w = scipy.linalg.solve_triangular(self.factor[0], u, lower=True)
        return w.T @ w

    def solve(self, u: FloatArray) -> FloatArray:
        return np.asarray(scipy.linalg.cho_solve(self.factor, u), dtype=np.float64)

    def step_quadratic(self) -> FloatArray:
        """As :meth:`GappedPrecision.step_quadratic`, at the observed days (NaN elsewhere):
        the step from record ``i`` on is 1 on records ``i..k-1``, so its quadratic form is
        the sum of the precision's block from ``(i, i)`` to the end."""
        M = self.solve(np.eye(len(self.observed)))
        tail = np.cumsum(np.cumsum(M[::-1, ::-1], axis=0), axis=1)[::-1, ::-1]
        out = np.full(self.n, np.nan)
        out[self.observed] = np.diag(tail)
        return out


def observed_precision(
    kappa: float, fraction: float, observed_days: np.ndarray
) -> GappedPrecision | DensePrecision:
    """``Cov~(z)_OO^-1`` of differences on ``observed_days`` (k,) (grid days >= 1,
    increasing), per unit scale: the fast gapped form for daily records with gaps, the
    dense one when the records are few on a long grid (``k^3 < m^2 N``)."""
    k, N = len(observed_days), int(observed_days[-1])
    if k**3 < (N - k) ** 2 * N:
        return DensePrecision.of(kappa, fraction, observed_days - 1)
    return GappedPrecision.of(increment_covariance_column(kappa, fraction, N), observed_days - 1)


@dataclass(frozen=True)
class RecordPrecision:
    """``Cov(y)^-1`` of the records themselves (first one included), at scale.

    ``y = (y_0, y_0 + z)`` with ``Cov(y_0, z) = [[b, -b 1^T], [-b 1, C_z]]`` (the white
    noise of the first record is in every difference): inverted by blocks around the
    fast ``C_z^-1 = C~^-1 / s^2`` of :func:`observed_precision`, with ``g = C_z^-1 1`` and
    the Schur complement ``Var(w_0 | z) = b - b^2 1^T g``.
    """

    precision: GappedPrecision | DensePrecision
    scale_m2: float  # s^2 = a + b
    white_m2: float  # b
    g: FloatArray  # C_z^-1 1 (n - 1,)
    schur_m2: float

    @classmethod
    def of(cls, kappa: float, a_m2: float, b_m2: float, days: np.ndarray) -> RecordPrecision:
        """For records on ``days`` (n,) (0 first, increasing) with power-law variance scale
        ``a_m2`` and white variance ``b_m2``."""
        scale = a_m2 + b_m2
        observed = days[1:]
        P = observed_precision(kappa, a_m2 / scale, observed)
        g = P.solve(np.ones((len(observed), 1)))[:, 0] / scale
        return cls(P, scale, b_m2, g, b_m2 - b_m2**2 * float(g.sum()))

    def solve(self, u: FloatArray) -> FloatArray:
        """``Cov(y)^-1 u`` (n, q) for ``u`` (n, q)."""
        v = u[1:] - u[0]  # (y_0, z) = M^-1 y
        cz_v = self.precision.solve(v) / self.scale_m2
        b = self.white_m2
        out0 = (u[0] + b * (self.g @ v)) / self.schur_m2
        out_z = cz_v + b * np.outer(self.g, out0)
        return np.vstack([out0 - out_z.sum(axis=0), out_z])  # M^-T

    def step_quadratic(self, days: np.ndarray) -> FloatArray:
        """``h_i^T Cov(y)^-1 h_i`` (n - 1,) for the steps ``h_i`` before record i = 1..n-1
        (records on ``days``): the z part plus the first record's ``(b^2 / schur) (g^T
        h)^2``."""
        hz = self.precision.step_quadratic()[days[1:] - 1] / self.scale_m2
        gh = np.cumsum(self.g[::-1])[::-1]
        return hz + self.white_m2**2 / self.schur_m2 * gh**2


@dataclass(frozen=True)
class GlsFit:
    """Generalised least squares of one component at fixed noise parameters."""

    log_likelihood: float
    scale_m2: float  # the profiled variance scale s^2 (a = s^2 f, b = s^2 (1 - f))
    parameters: FloatArray
    normal_inverse: FloatArray  # (X^T C~^-1 X)^-1: the parameters' covariance / s^2
    residual: FloatArray
    ones: FloatArray
    """``1^T C~^-1 [X y 1]`` (p + 2,): what the first record's level needs (the
    conditional expectation of its white noise given the differences)."""


def _restricted(
    n: int, p: int, quad: float, logdet: float, logdet_normal: float
) -> tuple[float, float]:
    """Restricted (REML) log-likelihood with the scale profiled, and that scale (m^2).

    ``-1/2 [(n - p) log(2 pi s2) + log det C~ + log det(X^T C~^-1 X) + (n - p)]`` with
    ``s2 = r^T C~^-1 r / (n - p)``: the likelihood of the residual contrasts, which does
    not pay for the ``p`` trajectory parameters with noise (Patterson & Thompson 1971);
    maximum likelihood proper underestimates the noise of short series.
    """
    s2 = quad / (n - p)
    return -0.5 * ((n - p) * np.log(2 * np.pi * s2) + logdet + logdet_normal + (n - p)), s2


def _gls(gram: FloatArray, logdet: float, X: FloatArray, y: FloatArray) -> GlsFit:
    """REML (scale profiled) and GLS of ``y = X beta + noise`` from the Gram matrix
    ``[X y 1]^T C~^-1 [X y 1]`` (p + 2, p + 2) and ``log det C~``."""
    p = X.shape[1]
    factor = scipy.linalg.cho_factor(gram[:p, :p], lower=True)
    rhs = gram[:p, p]
    beta = scipy.linalg.cho_solve(factor, rhs)
    quad = float(gram[p, p] - beta @ rhs)
    logdet_normal = 2.0 * float(np.sum(np.log(np.diag(factor[0]))))
    ll, s2 = _restricted(len(y), p, quad, logdet, logdet_normal)
    normal_inverse = scipy.linalg.cho_solve(factor, np.eye(p))
    return GlsFit(ll, s2, beta, normal_inverse, y - X @ beta, gram[p + 1].copy())


def component_likelihood(
    kappa: float, fraction: float, days: np.ndarray, X: FloatArray, y: FloatArray
) -> GlsFit:
    """REML and GLS of the differences ``y`` (k,) on the grid ``days`` (k,) (days since the
    first record, >= 1) with the design ``X`` (k, p): the fast path of this module."""
    P = observed_precision(kappa, fraction, days)
    return _gls(P.gram(np.column_stack([X, y, np.ones(len(y))])), P.logdet, X, y)


def dense_log_likelihood(
    kappa: float, fraction: float, days: np.ndarray, X: FloatArray, y: FloatArray
) -> GlsFit:
    """The same likelihood as :func:`component_likelihood` with the dense covariance
    ``(L T L^T)_OO`` and a Cholesky factorisation (O(n^3)): the check."""
    N = int(days.max())
    T = scipy.linalg.toeplitz(increment_covariance_column(kappa, fraction, N))
    C = np.cumsum(np.cumsum(T, axis=0), axis=1)[np.ix_(days - 1, days - 1)]
    L = scipy.linalg.cholesky(C, lower=True)
    W = scipy.linalg.solve_triangular(L, np.column_stack([X, y, np.ones(len(y))]), lower=True)
    return _gls(W.T @ W, 2.0 * float(np.sum(np.log(np.diag(L)))), X, y)


def structure_function_start(
    days: np.ndarray, residuals: FloatArray, kappa: float | None = None
) -> tuple[float, float]:
    """A start for the likelihood search: ``(kappa, fraction)`` from the structure function.

    The mean square of the differences of records ``m`` days apart is, under the model
    of this module, ``a V_kappa(m) + 2 b`` with ``V_kappa(m) = Var(delta_1 + ... +
    delta_m)`` of the unit-scale increments: linear in ``(a, b)`` at each ``kappa``. The
    index of a grid (step 0.05) whose non-negative weighted least-squares fit to the
    observed mean squares (m = 1, 2, 3, 4, 6, 8, ... up to a tenth of the span, relative
    errors) is best gives the start; gaps need nothing (pairs are taken where both days
    have a record) and each ``kappa`` costs microseconds. The estimates are moments,
    not maximum likelihood: only where the search begins.

    Parameters
    ----------
    days : (n,) int
        Days of the records since the first (0 first, increasing).
    residuals : (n,) float, metres
        The records less a least-squares trajectory.
    kappa : float, optional
        A fixed index (only the fraction is then estimated).
    """
    grid = np.full(int(days[-1]) + 1, np.nan)
    grid[days] = residuals
    lags = np.unique(np.round(np.geomspace(1, max(2.0, days[-1] / 10.0), 24)).astype(int))
    pairs = [(grid[m:] - grid[:-m]) ** 2 for m in lags]
    counts = np.array([np.isfinite(d).sum() for d in pairs])
    # a lag with no pair of records (weekly epochs, a lag of a day) is left out
    mean_square = np.array([np.nansum(d) for d in pairs]) / np.maximum(counts, 1)
    mean_square[counts == 0] = np.nan
    keep = np.isfinite(mean_square) & (mean_square > 0)
    lags, mean_square = lags[keep], mean_square[keep]
    if lags.size < 3:
        return -1.0, 0.5
    best = (np.inf, -1.0, 0.5)
    searched = [kappa] if kappa is not None else np.arange(*KAPPA_BOUNDS, 0.05)[1:]
    for k in searched:
        v = summed_increment_variance(float(k), int(lags[-1]))[lags]
        A = np.column_stack([v, 2.0 * np.ones_like(v)]) / mean_square[:, None]
        coef, misfit = scipy.optimize.nnls(A, np.ones_like(v))
        if misfit < best[0] and coef.sum() > 0:
            best = (misfit, float(k), float(coef[0] / coef.sum()))
    return best[1], best[2]


@dataclass(frozen=True)
class NoiseSimulator:
    """Draws of the noise model on days ``0..n_days`` (for Monte Carlo checks).

    ``kappa``, ``powerlaw_amplitude`` in m/yr^(-kappa/4) and ``white_m`` as in the
    module docstring; the increments are drawn with one Cholesky factor of their
    Toeplitz covariance (kept), the power law is their cumulative sum from 0.
    """

    kappa: float
    powerlaw_amplitude: float
    white_m: float
    factor: FloatArray

    @classmethod
    def of(
        cls, kappa: float, powerlaw_amplitude: float, white_m: float, n_days: int
    ) -> NoiseSimulator:
        a = powerlaw_amplitude**2 * DAY_YR ** (-kappa / 2.0)
        T = scipy.linalg.toeplitz(a * increment_autocovariance(kappa, n_days))
        return cls(kappa, powerlaw_amplitude, white_m, scipy.linalg.cholesky(T, lower=True))

    def draw(self, rng: np.random.Generator, days: np.ndarray) -> FloatArray:
        """One draw (len(days),), m, at ``days`` (ints in 0..n_days, day 0 the origin)."""
        p = np.concatenate([[0.0], np.cumsum(self.factor @ rng.standard_normal(len(self.factor)))])
        return p[days] + self.white_m * rng.standard_normal(len(days))
