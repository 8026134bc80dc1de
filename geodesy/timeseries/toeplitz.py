"""The covariance of a power-law process's daily increments (a Toeplitz matrix) and its
algebra: Durbin-Levinson, and the Gohberg-Semencul inverse applied by FFT."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.fft
import scipy.linalg
import scipy.optimize
from scipy.linalg.blas import daxpy, dcopy, ddot
from scipy.special import gammaln

from geodesy._typing import FloatArray
from geodesy.exceptions import CovarianceError

DAY_YR = 1.0 / 365.25
"""The grid step, years (the sampling interval ``dT`` of the amplitude convention)."""


KAPPA_BOUNDS = (-2.95, 0.95)
"""Spectral indices the estimation searches (the model holds for -3 < kappa < 1)."""


def increment_autocovariance(kappa: float, n: int) -> FloatArray:
    """``gamma(0..n-1)`` of the unit-scale increments of power-law noise of index ``kappa``."""
    d = -kappa / 2.0 - 1.0
    out = np.empty(n)
    out[0] = np.exp(gammaln(1.0 - 2.0 * d) - 2.0 * gammaln(1.0 - d))
    if n > 1:
        h = np.arange(1, n)
        out[1:] = out[0] * np.cumprod((h - 1.0 + d) / (h - d))
    return out


def summed_increment_variance(kappa: float, m_max: int) -> FloatArray:
    """``V(0..m_max)`` (m_max + 1,): the variance of the sum of ``m`` consecutive unit-scale
    increments of power-law noise of index ``kappa`` (``V(0) = 0``)."""
    gamma = increment_autocovariance(kappa, m_max + 1)
    h = np.arange(m_max + 1)
    # V(m) = m gamma(0) + 2 sum_{h=1}^{m-1} (m - h) gamma(h)
    c1 = np.concatenate([[0.0], np.cumsum(gamma[1:])])
    c2 = np.concatenate([[0.0], np.cumsum(h[1:] * gamma[1:])])
    m = h[1:]
    return np.concatenate([[0.0], m * gamma[0] + 2.0 * (m * c1[m - 1] - c2[m - 1])])


def increment_covariance_column(kappa: float, fraction: float, n: int) -> FloatArray:
    """First column (n,) of ``T~ = fraction * Gamma_kappa + (1 - fraction) * [2, -1, 0...]``:
    the increments' covariance per unit total variance scale (``a = s2 f``, ``b = s2 (1 - f)``)."""
    c = fraction * increment_autocovariance(kappa, n)
    c[0] += 2.0 * (1.0 - fraction)
    if n > 1:
        c[1] -= 1.0 - fraction
    return c


def durbin_levinson(c: FloatArray) -> tuple[FloatArray, float]:
    """``T^-1 e_1`` and ``log det T`` of the symmetric positive-definite Toeplitz ``T``
    with first column ``c``, by the Durbin-Levinson recursion (O(n^2) time, O(n) memory).

    The recursion is sequential: its cost is n steps of a dot product and a reversed
    axpy of length k, so these go straight to BLAS (``ddot`` with an offset, ``dcopy``
    with a negative increment, ``daxpy``): 12 ms for n = 3,650 on the project's machine,
    against 28 ms through numpy slices, whose per-call overhead dominates.

    Raises
    ------
    geodesy.exceptions.CovarianceError
        ``T`` is not positive definite.
    """
    n = len(c)
    c_reversed = np.ascontiguousarray(c[::-1])
    phi = np.zeros(n)  # the prediction coefficients of order k in phi[:k]
    reversed_phi = np.zeros(n)
    variances = np.empty(n)  # the prediction-error variances: det T is their product
    v = float(c[0])
    for k in range(n):
        if not v > 0:
            raise CovarianceError("durbin_levinson: the Toeplitz matrix is not positive definite")
        variances[k] = v
        if k + 1 == n:
            break
        r = (float(c[k + 1]) - ddot(phi, c_reversed, n=k, offy=n - k - 1)) / v
        if k:
            dcopy(phi, reversed_phi, n=k, incx=-1)
            daxpy(reversed_phi, phi, n=k, a=-r)  # phi_j -= r phi_{k-1-j}
        phi[k] = r
        v *= 1.0 - r * r
    x = np.empty(n)
    x[0] = 1.0
    x[1:] = -phi[: n - 1]
    return x / v, float(np.sum(np.log(variances)))


@dataclass(frozen=True)
class ToeplitzInverse:
    """``T^-1`` of a symmetric positive-definite Toeplitz matrix, applied by FFT.

    Gohberg-Semencul: with ``x = T^-1 e_1``, ``T^-1 = (A A^T - B B^T) / x_0``, ``A`` and
    ``B`` lower-triangular Toeplitz with first columns ``x`` and ``(0, x_{n-1}, ..., x_1)``.
    """

    n: int
    size: int  # FFT length >= 2n
    x: FloatArray
    b: FloatArray
    fa: np.ndarray
    fb: np.ndarray
    x0: float
    logdet: float

    @classmethod
    def of(cls, c: FloatArray) -> ToeplitzInverse:
        x, logdet = durbin_levinson(c)
        n = len(c)
        size = scipy.fft.next_fast_len(2 * n, real=True)
        b = np.zeros(n)
        b[1:] = x[:0:-1]
        fa, fb = scipy.fft.rfft(x, size), scipy.fft.rfft(b, size)
        return cls(n, size, x, b, fa, fb, float(x[0]), logdet)

    def differenced_rows(self, days: np.ndarray) -> tuple[FloatArray, FloatArray]:
        """Rows ``(A^T D e_j)^T`` and ``(B^T D e_j)^T`` (len(days), n) for ``j`` in ``days``
        (``j < n - 1``: the last day of the grid always has a record), ``D e_j = e_j -
        e_{j+1}``: ``(A^T e_j)_k = x_{j-k}`` for ``k <= j``, else 0, so row ``j`` is
        ``d_{j+1-k}`` with ``d_i = x_{i-1} - x_i`` (``x_{-1} = 0``): one gather from a
        window of the reversed ``d``."""
        out = []
        for f in (self.x, self.b):
            d = np.concatenate([[0.0], f]) - np.concatenate([f, [0.0]])  # d_0 .. d_n
            padded = np.concatenate([d[::-1], np.zeros(self.n)])
            windows = np.lib.stride_tricks.sliding_window_view(padded, self.n)
            out.append(windows[self.n - 1 - days])  # window s, element k: d_{n - s - k}
        return out[0], out[1]

    def _lower(self, f: np.ndarray, v: FloatArray) -> FloatArray:
        """Lower-triangular Toeplitz times the rows of ``v`` (q, n): FFTs along rows."""
        fv = scipy.fft.rfft(v, self.size, axis=1)
        return scipy.fft.irfft(f * fv, self.size, axis=1)[:, : self.n]

    def _upper(self, f: np.ndarray, v: FloatArray) -> FloatArray:
        return self._lower(f, v[:, ::-1])[:, ::-1]

    def transposed_products(self, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(A^T v^T)^T`` and ``(B^T v^T)^T`` for the rows of ``v`` (q, n), from one FFT
        of ``v``: ``v^T T^-1 v = (|A^T v|^2 - |B^T v|^2) / x_0`` needs nothing more."""
        fv = scipy.fft.rfft(v[:, ::-1], self.size, axis=1)
        a, b = (scipy.fft.irfft(f * fv, self.size, axis=1) for f in (self.fa, self.fb))
        return a[:, self.n - 1 :: -1], b[:, self.n - 1 :: -1]

    def solve_rows(self, v: FloatArray) -> FloatArray:
        """``(T^-1 v^T)^T`` for ``v`` (q, n): q right-hand sides as rows (contiguous FFTs)."""
        a = self._lower(self.fa, self._upper(self.fa, v))
        b = self._lower(self.fb, self._upper(self.fb, v))
        return (a - b) / self.x0
