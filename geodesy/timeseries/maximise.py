"""The box-constrained quasi-Newton search the noise estimation maximises the likelihood
with, and the curvature of the likelihood at its maximum."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from geodesy._typing import FloatArray
from geodesy.timeseries.toeplitz import KAPPA_BOUNDS


@dataclass(frozen=True)
class Axis:
    """A searched parameter: the stencil's step, bounds, the forward-gradient step
    (about the resolution the parameter needs), the largest step of the search, and
    beyond which |value| its bound is tried when the gradient points there (None: never)."""

    h: float
    lower: float
    upper: float
    tol: float
    largest: float
    probe: float | None = None


INDEX_AXIS = Axis(0.02, *KAPPA_BOUNDS, tol=1e-3, largest=0.5)


# The logit of the power law's share. Towards a bound (no white noise, or no power law)
# the log-likelihood approaches its limit like exp(-|u|): Newton's steps stay near 1 and
# would creep for ten iterations, so past |u| = 3 the bound itself is tried.
SHARE_AXIS = Axis(0.05, -12.0, 12.0, tol=2.5e-3, largest=2.0, probe=3.0)


def maximise(
    f: Callable[[FloatArray], float],
    x: FloatArray,
    axes: Sequence[Axis],
    max_iter: int = 30,
) -> tuple[FloatArray, float, FloatArray]:
    """Maximise ``f`` over a box by a quasi-Newton method: the point, ``f`` and the
    gradient there.

    The log-likelihood of the noise parameters is close to quadratic near its maximum
    and each evaluation costs O(N^2), so evaluations are what to save: one
    finite-difference stencil at the start gives the Hessian (central second
    differences, forward cross terms), each later point only a forward gradient (n
    evaluations) and a symmetric-rank-one update of the Hessian (the search's model, not
    the curvature to report: see :func:`curvature`).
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
    axes: Sequence[Axis], x: FloatArray, g: FloatArray, lo: FloatArray, hi: FloatArray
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


def curvature(
    f: Callable[[FloatArray], float],
    x: FloatArray,
    fx: float,
    g: FloatArray,
    axes: Sequence[Axis],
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


def concave_inverse(H: FloatArray, free: np.ndarray) -> FloatArray | None:
    """The covariance of maximum-likelihood estimates from the Hessian ``H`` of the
    log-likelihood: ``(-H)^-1`` over the ``free`` parameters, zero rows and columns for
    those on a bound; ``None`` where it is not concave or nothing is free."""
    sub = H[np.ix_(free, free)]
    if not free.any() or not np.all(np.linalg.eigvalsh(sub) < 0):
        return None
    out = np.zeros_like(H)
    out[np.ix_(free, free)] = np.linalg.inv(-sub)
    return out
