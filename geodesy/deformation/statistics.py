"""Test statistics of a fitted similarity: global test, per-station tests, MDB, ellipses.

Conventions (one place for all of them):

* **Global test.** ``T = 2J = sum e^T W e``. Covariances taken as absolute:
  ``T ~ chi^2(f)``, ``f = 3n - m``. Taken as relative (``variance_known=False``):
  ``F = (T / f) / sigma0^2 ~ F(f, f0)`` with the a-priori variance factor
  ``sigma0^2`` and its degrees of freedom ``f0`` (``inf`` reduces it to the chi^2
  form). The hypothesis "all stations follow one similarity" is rejected when
  the p-value is below ``alpha``.
* **Per-station test** (the 3-D congruence test of one point). For a station in
  the fit, ``T_a = e_a^T Q_a^+ e_a`` with the residual covariance ``Q_a`` of the
  adjustment; it is the likelihood-ratio statistic for a displacement of that
  station alone, ``chi^2(r)`` with ``r = rank(Q_a)`` (3 unless the station has no
  redundancy in some direction). For a station outside the fit, ``d_a`` (its
  displacement relative to the fitted similarity) with covariance
  ``V_a + A_a Sigma A_a^T`` and ``T_a = d_a^T Q^-1 d_a ~ chi^2(3)``. With relative
  covariances, ``F_a = (T_a / r) / s_a^2 ~ F(r, f - r)`` where ``s_a^2 = (2J - T_a)
  / (f - r)`` is the variance factor without that station's contribution.
* **w-test** (Baarda) in the direction ``c`` (East, North, Up):
  ``w = c^T W e / sqrt(c^T W Q W c) ~ N(0, 1)``.
* **MDB** (minimal detectable bias) of the 3-D test in direction ``c``, at level
  ``alpha`` and power ``1 - beta``: ``sqrt(lambda0 / (c^T W Q W c))`` with
  ``lambda0`` the non-centrality at which ``chi^2(r, lambda0)`` exceeds the
  critical value with probability ``1 - beta``.
* **Redundancy**: ``R_a = Q_a W_a``; its trace summed over the stations is ``f``.
* **Ellipses**: from the 2x2 East/North block; semi-axes are square roots of its
  eigenvalues (1 sigma, 39.4 %), times ``sqrt(chi^2_2(0.95)) = 2.4477`` for 95 %;
  azimuth of the major axis clockwise from North, in [0, 180) degrees.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from functools import cache
from typing import TYPE_CHECKING, Any, TypedDict

import numpy as np
from scipy import optimize, stats

from geodesy._typing import BoolArray, FloatArray, IntArray

if TYPE_CHECKING:
    from geodesy.options import AnalysisOptions

ELLIPSE_95_SCALE = float(np.sqrt(stats.chi2.ppf(0.95, 2)))
"""Factor from 1-sigma to 95 % horizontal error ellipse (2.4477)."""


@dataclass(frozen=True)
class GlobalTest:
    """The test that all stations follow one similarity.

    Attributes
    ----------
    statistic : float
        ``2J`` (chi^2 form) or ``2J / f / sigma0^2`` (F form).
    distribution : str
        ``"chi2(f)"`` or ``"F(f, f0)"``.
    dof : int
        ``f = 3n - m``.
    critical_value : float
        Quantile ``1 - alpha`` of the distribution.
    p_value : float
    alpha : float
    passed : bool
        ``p_value >= alpha``: no evidence against a common similarity.
    variance_factor : float
        A-posteriori variance factor ``2J / f``.
    """

    statistic: float
    distribution: str
    dof: int
    critical_value: float
    p_value: float
    alpha: float
    passed: bool
    variance_factor: float


@dataclass(frozen=True)
class GlobalTests:
    """:class:`GlobalTest` of many fits: arrays over the fits (one alpha, one distribution
    family)."""

    statistic: FloatArray  # (B,)
    dof: IntArray  # (B,)
    critical_value: FloatArray  # (B,)
    p_value: FloatArray  # (B,)
    passed: BoolArray  # (B,)
    variance_factor: FloatArray  # (B,)
    alpha: float
    prior_dof: float | None  # None: chi^2 form, else the F form's f0

    def at(self, k: int) -> GlobalTest:
        """The test of fit ``k``."""
        dof = int(self.dof[k])
        name = f"chi2({dof})" if self.prior_dof is None else f"F({dof}, {self.prior_dof:g})"
        return GlobalTest(
            statistic=float(self.statistic[k]),
            distribution=name,
            dof=dof,
            critical_value=float(self.critical_value[k]),
            p_value=float(self.p_value[k]),
            alpha=self.alpha,
            passed=bool(self.passed[k]),
            variance_factor=float(self.variance_factor[k]),
        )


def global_tests(
    two_j: FloatArray,
    dof: IntArray,
    *,
    alpha: float = 0.05,
    variance_known: bool = True,
    prior_variance: float = 1.0,
    prior_dof: float = np.inf,
) -> GlobalTests:
    """:func:`global_test` of fits with ``2J = two_j`` and ``dof`` degrees of freedom (B,)."""
    two_j, dof = np.asarray(two_j, dtype=float), np.asarray(dof, dtype=np.int64)
    vf = two_j / dof
    dist, shapes, per_dof = _distribution(dof, variance_known, prior_dof)
    statistic = (vf if per_dof else two_j) / prior_variance
    p = dist.sf(statistic, *shapes)
    return GlobalTests(
        statistic=statistic,
        dof=dof,
        critical_value=dist.ppf(1 - alpha, *shapes),
        p_value=p,
        passed=p >= alpha,
        variance_factor=vf,
        alpha=alpha,
        prior_dof=prior_dof if per_dof else None,
    )


class GlobalTestSettings(TypedDict):
    """The keywords of :func:`global_test`, :func:`global_tests` and :func:`critical_two_j`
    that an analysis's options set (:func:`global_test_settings`)."""

    alpha: float
    variance_known: bool
    prior_variance: float
    prior_dof: float


def global_test_settings(options: AnalysisOptions) -> GlobalTestSettings:
    """The global test's keywords of ``options``; its ``prior_dof`` None (infinite) is
    ``inf`` here."""
    return GlobalTestSettings(
        alpha=options.alpha,
        variance_known=options.variance_known,
        prior_variance=options.prior_variance,
        prior_dof=np.inf if options.prior_dof is None else options.prior_dof,
    )


def global_test(
    two_j: float,
    dof: int,
    *,
    alpha: float = 0.05,
    variance_known: bool = True,
    prior_variance: float = 1.0,
    prior_dof: float = np.inf,
) -> GlobalTest:
    """Global test of a fit with ``2J = two_j`` and ``dof`` degrees of freedom.

    Examples
    --------
    >>> g = global_test(29.0, 29)
    >>> g.passed, round(g.p_value, 3)
    (True, 0.465)
    """
    tests = global_tests(
        np.array([two_j]),
        np.array([dof]),
        alpha=alpha,
        variance_known=variance_known,
        prior_variance=prior_variance,
        prior_dof=prior_dof,
    )
    return tests.at(0)


def critical_two_j(
    dof: int,
    *,
    alpha: float = 0.05,
    variance_known: bool = True,
    prior_variance: float = 1.0,
    prior_dof: float = np.inf,
) -> float:
    """The largest ``2J`` at ``dof`` that :func:`global_test` passes (same arguments).

    Examples
    --------
    >>> round(critical_two_j(2), 4)  # chi2(2) at 95 %
    5.9915
    """
    dist, shapes, per_dof = _distribution(dof, variance_known, prior_dof)
    return float(dist.ppf(1 - alpha, *shapes)) * prior_variance * (dof if per_dof else 1)


def _distribution(
    dof: int | IntArray, variance_known: bool, prior_dof: float
) -> tuple[stats.rv_continuous, tuple[Any, ...], bool]:
    """The test's distribution, its shapes, and whether its statistic is 2J per dof."""
    # the distributions' methods with their parameters, not frozen distributions: freezing
    # builds a new distribution object (its docstrings and argument parsers) per call
    if variance_known or not np.isfinite(prior_dof):
        return stats.chi2, (dof,), False
    return stats.f, (dof, prior_dof), True


@dataclass(frozen=True)
class Ellipse:
    """A horizontal error ellipse (m, degrees)."""

    semi_major_m: float
    semi_minor_m: float
    azimuth_deg: float
    semi_major_95_m: float
    semi_minor_95_m: float


def horizontal_ellipses(cov_enu: FloatArray) -> list[Ellipse]:
    """Ellipses of the East/North blocks of (n, 3, 3) ENU covariances (m^2)."""
    ev, vec = np.linalg.eigh(cov_enu[:, :2, :2])
    axes = np.sqrt(np.clip(ev, 0, None))
    # the eigenvector of the larger eigenvalue: its east and north components
    azimuth = np.degrees(np.arctan2(vec[:, 0, 1], vec[:, 1, 1])) % 180.0
    return [
        Ellipse(hi, lo, az, ELLIPSE_95_SCALE * hi, ELLIPSE_95_SCALE * lo)
        for (lo, hi), az in zip(axes.tolist(), azimuth.tolist(), strict=True)
    ]


@cache
def noncentrality(df: int, alpha: float, power: float) -> float:
    """``lambda0`` with ``P(chi^2(df, lambda0) > chi^2_{1-alpha}(df)) = power``."""
    crit = stats.chi2.ppf(1 - alpha, df)
    return float(optimize.brentq(lambda lam: stats.ncx2.sf(crit, df, lam) - power, 1e-9, 1e4))


@dataclass(frozen=True)
class PointTest:
    """Per-station statistics (arrays over stations)."""

    statistic: FloatArray  # (n,) chi^2 or F value
    dof: FloatArray  # (n,) r (numerator degrees of freedom)
    p_value: FloatArray  # (n,)
    w_enu: FloatArray  # (n, 3)
    redundancy_enu: FloatArray  # (n, 3); nan for stations outside the fit
    mdb_enu_m: FloatArray  # (n, 3)

    def reshaped(self, *shape: int) -> PointTest:
        """The same tests with the station axis as ``shape`` (e.g. epochs, stations)."""
        return PointTest(
            *(
                getattr(self, f.name).reshape(*shape, *getattr(self, f.name).shape[1:])
                for f in fields(self)
            )
        )


def point_tests(
    d: FloatArray,
    Q: FloatArray,
    g: FloatArray,
    M: FloatArray,
    R: FloatArray,
    enu: FloatArray,
    *,
    fitted: BoolArray,
    two_j: float | FloatArray,
    dof: int | FloatArray,
    alpha: float,
    power: float,
    variance_known: bool,
) -> PointTest:
    """Per-station tests; all arrays are in m / m^2 (see the module conventions).

    Parameters
    ----------
    d : (n, 3) ndarray
        Residual (stations in the fit) or displacement (outside), ECEF, m.
    Q : (n, 3, 3) ndarray
        Its covariance, m^2: the station's block of the residual covariance
        ``Q_e = V - A Sigma A^T`` in the fit, of the displacement's outside.
    g, M : (n, 3) and (n, 3, 3) ndarray
        What the data say about a bias ``b`` at the station: ``g`` its normal-equation
        right-hand side and ``M`` its information (``b_hat = M^+ g``). In the fit,
        ``g = (V^-1 e)_a`` and ``M = (V^-1 Q_e V^-1)_aa`` (blocks: ``W e`` and
        ``W Q W``); outside, ``M = Q^+`` and ``g = M d``.
    R : (n, 3, 3) ndarray
        ``(Q_e V^-1)_aa``, whose diagonal in the reporting axes is the redundancy
        (read for the stations in the fit only).
    enu : (n, 3, 3) ndarray
        ECEF -> ENU rotations (rows E, N, U).
    fitted : (n,) bool ndarray
        Whether each station is in the fit.
    two_j, dof : float, int or (n,) ndarray
        ``2J`` and ``f`` of the fit, for the relative-covariance F form (per station when
        the stations are those of several fits).
    """
    n = d.shape[0]
    ev, vec = np.linalg.eigh(Q)
    tol = 1e-9 * ev[:, -1:]
    keep = ev > tol
    proj = np.einsum("nij,ni->nj", vec, d)  # components on the eigenvectors
    T = np.sum(np.where(keep, proj**2 / np.where(keep, ev, 1.0), 0.0), axis=1)
    r = keep.sum(axis=1).astype(float)
    mc = np.einsum("nki,nij,nkj->nk", enu, M, enu)  # c^T M c for c = E, N, U
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.einsum("nki,ni->nk", enu, g) / np.sqrt(mc)
        lam = np.full(n, np.nan)
        for k in np.unique(r[r > 0]).tolist():  # at most 3 ranks: one root each
            lam[r == k] = noncentrality(int(k), alpha, power)
        mdb = np.sqrt(lam[:, None] / mc)
    redundancy = np.full((n, 3), np.nan)
    redundancy[fitted] = np.einsum("nki,nij,nkj->nk", enu, R, enu)[fitted]
    if variance_known:
        p = stats.chi2.sf(T, r)
        stat = T
    else:
        rest = np.where(fitted, two_j - T, two_j)
        dof_rest = np.where(fitted, dof - r, dof)
        with np.errstate(divide="ignore", invalid="ignore"):
            stat = (T / r) / (rest / dof_rest)
        p = stats.f.sf(stat, r, dof_rest)
    return PointTest(stat, r, p, w, redundancy, mdb)
