"""Deformation analysis of two epochs: which stations did not follow the network's similarity.

Stable-point detection (congruence analysis), three ways (``"none"`` keeps every
station and only tests):

* ``"exclusion"`` (default): fit all stations; while the global test fails,
  remove the station with the smallest per-station p-value and refit (one at a
  time). The classical iterative data snooping of congruence analysis.
* ``"robust"``: iteratively reweighted fit (IWST-style, Huber weights on each
  station's Mahalanobis norm with threshold ``sqrt(chi^2_3(1 - alpha))``); stations
  whose weight stays below 1 and whose displacement test, relative to a fit of
  the fully weighted stations, is significant at ``alpha / n`` (Bonferroni: all n
  stations are tested) are taken as moved; the stable set is refitted and tested.
* ``"combinatorial"`` (n <= 16, at most 5000 fits): the largest subset of stations
  that passes the global test, ties broken by the smallest J; exact, with subsets
  that contain a failing triple skipped (see :func:`_combinatorial`).

The search never goes below 3 stations (and never to a collinear set); when the
global test still fails there, the result says the network is undecidable.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from functools import cached_property
from itertools import combinations
from math import comb
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike
from scipy import stats

from geodesy._typing import BoolArray, FloatArray
from geodesy.budget import check_budget
from geodesy.covariance import (
    CombinedCovariance,
    EpochCovariances,
    blocks_of,
    epoch_covariances,
    inverse_spd,
)
from geodesy.deformation.statistics import (
    Ellipse,
    GlobalTest,
    PointTest,
    critical_two_j,
    global_test,
    horizontal_ellipses,
    point_tests,
)
from geodesy.exceptions import (
    DegenerateGeometryError,
    InputShapeError,
    OptionError,
    UnknownStationError,
)
from geodesy.frames import AXES_LABELS, AxesLabels, LocalAxes, local_axes
from geodesy.options import (
    AnalysisOptions,
    Covariance,
    Detection,
    EstimationOptions,
    Initial,
    Method,
    TransformModel,
    Uncertainty,
    resolve,
)
from geodesy.similarity import SimilarityResult
from geodesy.similarity._parameters import N_PARAMETERS
from geodesy.similarity.estimate import estimate_validated, validate_points

_DEFAULT = AnalysisOptions()
MIN_STATIONS = 3
COMBINATORIAL_MAX_STATIONS = 16
"""Most stations the combinatorial search takes (2^16 subsets are enumerated)."""
COMBINATORIAL_MAX_FITS = 5000
"""Most fits it does (all subsets of 12 stations are 4017): beyond, it stops with an
:class:`~geodesy.exceptions.OptionError` instead of holding a core for minutes."""
ROBUST_MAX_ITER = 50


@dataclass(frozen=True)
class StationRecord:
    """What the analysis says about one station.

    Displacements are ``target - (S source + t)`` of the similarity fitted to the
    stable set: the fitted residual for a station in that set, the motion
    relative to the stable network for one outside it. ENU is the local frame at
    the station's source position (GRS80).

    Attributes
    ----------
    id : str
    stable : bool
        In the stable set the final similarity is fitted to.
    moved : bool
        Detected as moved (excluded by the detection).
    displacement_ecef_m, displacement_enu_m : (3,) ndarray
        m.
    covariance_enu_m2 : (3, 3) ndarray
        Covariance of ``displacement_enu_m`` (m^2): the adjustment's residual
        covariance in the fit, the prediction covariance outside.
    sigma_enu_m : (3,) ndarray
    ellipse : Ellipse
        Horizontal error ellipse of the displacement.
    statistic, dof, p_value : float
        Per-station test (see :mod:`geodesy.deformation.statistics`).
    significant : bool
        ``p_value < alpha``.
    w_enu : (3,) ndarray
        Baarda w-tests in E, N, U.
    redundancy_enu : (3,) ndarray
        Redundancy numbers in E, N, U (NaN outside the fit).
    mdb_enu_m : (3,) ndarray
        Minimal detectable displacement in E, N, U (m).
    motion_enu_m : (3,) ndarray
        The station's motion relative to the similarity of the *other* stable stations
        (m): ``displacement_enu_m`` outside the fit; inside it the deletion residual
        ``V Q^+ e``, which the redundancy of the fit does not shrink (the fitted residual
        when fewer than 3 other stable stations remain). What monitoring reports
        (:mod:`geodesy.monitoring`).
    motion_covariance_enu_m2, motion_sigma_enu_m
        Its covariance (m^2), ``V Q^+ V`` inside the fit, and standard deviations (m).
    """

    id: str
    stable: bool
    moved: bool
    displacement_ecef_m: FloatArray
    displacement_enu_m: FloatArray
    covariance_enu_m2: FloatArray
    sigma_enu_m: FloatArray
    ellipse: Ellipse
    statistic: float
    dof: float
    p_value: float
    significant: bool
    w_enu: FloatArray
    redundancy_enu: FloatArray
    mdb_enu_m: FloatArray
    motion_enu_m: FloatArray
    motion_covariance_enu_m2: FloatArray
    motion_sigma_enu_m: FloatArray


@dataclass(frozen=True)
class DeformationResult:
    """The outcome of :func:`analyze_deformation`.

    Attributes
    ----------
    stable_ids, moved_ids : tuple of str
    similarity : SimilarityResult
        The similarity fitted to the stable set.
    global_test : GlobalTest
        Of that fit.
    stations : tuple of StationRecord
        In the order of the input.
    decided : bool
        False when the global test still fails with the minimum of stations left.
    history : tuple of str
        The decisions taken, in order.
    options : AnalysisOptions
        The options the analysis ran with (``detection``, ``alpha``, ``power``, ...).
    axes : {"enu", "xyz"}
        What the ``*_enu_m`` components of the station records are: East, North, Up
        for geocentric input, the input's own x, y, z axes otherwise
        (:func:`geodesy.frames.local_axes`).
    """

    stable_ids: tuple[str, ...]
    moved_ids: tuple[str, ...]
    similarity: SimilarityResult
    global_test: GlobalTest
    stations: tuple[StationRecord, ...]
    decided: bool
    history: tuple[str, ...]
    options: AnalysisOptions
    axes: LocalAxes

    @property
    def axes_labels(self) -> AxesLabels:
        """Names and report order of the displacement components (``axes``)."""
        return AXES_LABELS[self.axes]

    @property
    def detection(self) -> Detection:
        """The stable-point detection used."""
        return self.options.detection

    @property
    def alpha(self) -> float:
        """Significance level of every test."""
        return self.options.alpha

    @property
    def power(self) -> float:
        """Power ``1 - beta`` the MDBs refer to."""
        return self.options.power

    def station(self, station_id: str) -> StationRecord:
        """The record of one station (:class:`~geodesy.exceptions.UnknownStationError`, a
        ``KeyError``, if absent)."""
        for rec in self.stations:
            if rec.id == station_id:
                return rec
        raise UnknownStationError(station_id)


def analyze_deformation(
    source: ArrayLike,
    target: ArrayLike,
    source_cov: ArrayLike,
    target_cov: ArrayLike,
    *,
    cross_cov: ArrayLike | None = None,
    options: AnalysisOptions | None = None,
    ids: Sequence[str] | None = None,
    alpha: float = _DEFAULT.alpha,
    power: float = _DEFAULT.power,
    detection: Detection = _DEFAULT.detection,
    method: Method = _DEFAULT.method,
    model: TransformModel = _DEFAULT.model,
    initial: Initial = _DEFAULT.initial,
    tol: float = _DEFAULT.tol,
    max_iter: int = _DEFAULT.max_iter,
    conditioning: bool = _DEFAULT.conditioning,
    centre: ArrayLike | None = _DEFAULT.centre,
    uncertainty: Uncertainty = _DEFAULT.uncertainty,
    covariance: Covariance = _DEFAULT.covariance,
    variance_known: bool = _DEFAULT.variance_known,
    prior_variance: float = _DEFAULT.prior_variance,
    prior_dof: float | None = _DEFAULT.prior_dof,
) -> DeformationResult:
    """Find the stations that moved relative to the rest of the network.

    Parameters
    ----------
    source, target : (n, 3) array_like
        ECEF coordinates of epoch 1 ("from") and epoch 2 ("to"), m.
    source_cov, target_cov : (n, 3, 3) or (3n, 3n) array_like
        Covariances, m^2: per-station blocks or the full matrix of the epoch in station
        order (as :func:`geodesy.estimate_similarity` takes them).
    cross_cov : (3n, 3n) array_like, optional
        ``Cov(source noise, target noise)``, m^2, for epochs of one adjustment.
    options : AnalysisOptions, optional
        All the options below as one object (:mod:`geodesy.options` documents
        each); give either ``options`` or the keywords.
    ids : sequence of str, optional
        Station ids (default ``"0"``, ``"1"``, ...).
    alpha : float
        Significance level of every test (global and per station).
    power : float
        Power for the minimal detectable displacements.
    detection : {"exclusion", "robust", "combinatorial", "none"}
        Stable-point search (see the module docstring); ``"none"`` fits all stations.
    method, model, initial, tol, max_iter, conditioning, centre, uncertainty, covariance
        The estimation options (:class:`geodesy.EstimationOptions`), used by
        every fit of the search and by the final one. With full covariances
        (``covariance="full"``) every subset of stations takes the sub-matrices, the
        station tests use the full ``V^-1`` and ``Q_e`` (see :meth:`_Context.station_tests`)
        and a station outside the fit is judged on its displacement conditional on
        the fitted stations' residuals.
    variance_known : bool
        True: covariances are absolute, chi^2 tests. False: relative, F tests
        with the a-priori variance factor ``prior_variance`` and its ``prior_dof``
        (``None``: infinite).

    Returns
    -------
    DeformationResult

    Raises
    ------
    DegenerateGeometryError
        Fewer than 3 usable stations.
    OptionError
        An option outside its choices or bounds, or both ``options`` and keywords.
    """
    # the keywords are this function's parameters: the options are built from them (and
    # validated) in one place, geodesy.options
    opts = resolve(options, AnalysisOptions.from_mapping(locals()), "analyze_deformation")
    src = np.asarray(source, dtype=float)
    tgt = np.asarray(target, dtype=float)
    n = src.shape[0] if src.ndim == 2 else 0
    names = tuple(ids) if ids is not None else tuple(str(i) for i in range(n))
    if len(names) != n or len(set(names)) != n:
        raise InputShapeError("analyze_deformation: ids must be unique, one per station.")
    covs = epoch_covariances(
        source_cov,
        target_cov,
        cross_cov,
        n,
        mode=opts.covariance,
        ids=names,
        context="analyze_deformation: ",
    )
    src, tgt = validate_points(src, tgt, names)
    ctx = _Context(src, tgt, covs, names, opts, opts.estimation)
    fit_all = ctx.fit(np.ones(n, dtype=bool))  # raises for < 3 stations, collinear, ...
    if opts.detection == "none":
        stable, history, decided = (
            np.ones(n, dtype=bool),
            [describe_test(ctx.test(fit_all), n)],
            True,
        )
    elif opts.detection == "exclusion":
        stable, history, decided = _exclusion(ctx, fit_all)
    elif opts.detection == "robust":
        stable, history, decided = _robust(ctx)
    else:
        stable, history, decided = _combinatorial(ctx)
    return ctx.result(stable, history, decided)


@dataclass(frozen=True)
class StationParts:
    """Every station against its fit (m, m^2; see :func:`point_tests` for g, M, R): the
    stations of one fit (n, ...), or of a batch's fits (B, n, ...)."""

    d: FloatArray  # (..., n, 3) residual in the fit, displacement outside
    Q: FloatArray  # (..., n, 3, 3) its covariance
    g: FloatArray  # (..., n, 3)
    M: FloatArray  # (..., n, 3, 3)
    R: FloatArray  # (..., n, 3, 3)
    tests: PointTest  # over the same leading axes


@dataclass
class _Context:
    src: FloatArray
    tgt: FloatArray
    covs: EpochCovariances
    ids: tuple[str, ...]
    options: AnalysisOptions
    estimation: EstimationOptions  # options.estimation, built once for every fit
    _fits: dict[bytes, SimilarityResult] = field(default_factory=dict)  # by mask, unweighted

    @cached_property
    def axes(self) -> tuple[FloatArray, LocalAxes]:
        """Rotations to the reporting axes and their kind (once: the detection loop reuses it)."""
        return local_axes(self.src)

    def fit(self, mask: BoolArray, scale: FloatArray | None = None) -> SimilarityResult:
        """The fit of the stations in ``mask`` (covariances inflated by ``scale``, the robust
        weights); unweighted fits are kept: the final result refits the stable set the
        search ended with, which it has fitted already (all stations, when none moved)."""
        if scale is not None:
            return self._fit(mask, scale)
        key = mask.tobytes()
        if key not in self._fits:
            self._fits[key] = self._fit(mask, None)
        return self._fits[key]

    def _fit(self, mask: BoolArray, scale: FloatArray | None) -> SimilarityResult:
        covs = self.covs.subset(mask)
        if scale is not None:  # robust down-weighting: inflate both epochs' covariance
            covs = covs.inflated(scale[mask])
        ids = [i for i, m in zip(self.ids, mask, strict=True) if m]
        return estimate_validated(self.src[mask], self.tgt[mask], covs, self.estimation, ids)

    def test(self, fit: SimilarityResult) -> GlobalTest:
        o = self.options
        return global_test(
            2 * fit.cost,
            fit.dof,
            alpha=o.alpha,
            variance_known=o.variance_known,
            prior_variance=o.prior_variance,
            prior_dof=np.inf if o.prior_dof is None else o.prior_dof,
        )

    def station_tests(self, mask: BoolArray, fit: SimilarityResult) -> StationParts:
        """Every station w.r.t. ``fit`` of the stations in ``mask``, and its tests.

        Blocks: in the fit, the residual ``e_a`` with ``Q_a = V_a - A_a Sigma A_a^T``,
        ``g = W e``, ``M = W Q W``; outside, the displacement with the prediction
        covariance ``V_a + A_a Sigma A_a^T``. Full: in the fit ``Q_a`` is the station's
        block of the full ``Q_e``, ``g = (V^-1 e)_a`` and ``M = (V^-1 Q_e V^-1)_aa``;
        outside, the displacement less what the fitted residuals predict of its noise
        (``d_o - V_of V_ff^-1 e_f``) with its covariance.
        """
        d = self.tgt - fit.transform(self.src)
        d[mask] = fit.residuals
        parts = (
            self._full_parts(mask, fit, d) if self.covs.full else self._block_parts(mask, fit, d)
        )
        Q, g, M, R = parts
        enu, _ = self.axes
        tests = point_tests(
            d,
            Q,
            g,
            M,
            R,
            enu,
            fitted=mask,
            two_j=2 * fit.cost,
            dof=fit.dof,
            alpha=self.options.alpha,
            power=self.options.power,
            variance_known=self.options.variance_known,
        )
        return StationParts(d, Q, g, M, R, tests)

    def _block_parts(
        self, mask: BoolArray, fit: SimilarityResult, d: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        S = fit.scale * fit.rotation_matrix
        V = S @ self.covs.source @ S.T + self.covs.target
        Q = V + fit.transform_covariance(self.src)  # outside the fit: prediction
        Q[mask] = fit.residual_covariance  # in the fit: the adjustment's residual covariance
        return (Q, *bias_information(mask, inverse_spd(V, ids=self.ids), Q, d))

    def _full_parts(
        self, mask: BoolArray, fit: SimilarityResult, d: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        n = len(self.ids)
        S = fit.scale * fit.rotation_matrix
        V_all = CombinedCovariance(self.covs).dense(S)  # (3n, 3n), m^2
        rows = np.repeat(mask, 3)
        f, o = np.flatnonzero(rows), np.flatnonzero(~rows)
        factor = scipy.linalg.cho_factor(V_all[np.ix_(f, f)], lower=True)
        # the design at the ML true positions in the fit (as its covariance was), at the
        # data outside it (as a prediction of those points)
        A_f = fit.transform_jacobian(fit.source_adjusted).reshape(-1, 7)
        A_o = fit.transform_jacobian(self.src[~mask]).reshape(-1, 7)
        C = fit.theta_covariance
        PA = scipy.linalg.cho_solve(factor, A_f)  # V_ff^-1 A_f
        g = np.zeros((n, 3))
        g[mask] = scipy.linalg.cho_solve(factor, d[mask].reshape(-1)).reshape(-1, 3)
        # diagonal blocks of V_ff^-1 from the inverse of its Cholesky factor
        L_inv = scipy.linalg.solve_triangular(factor[0], np.eye(f.size), lower=True)
        columns = L_inv.reshape(f.size, -1, 3)  # (P)_aa = (L^-1 e_a)^T (L^-1 e_a)
        P_blocks = np.einsum("kai,kaj->aij", columns, columns)
        PA3 = PA.reshape(-1, 3, 7)
        M = np.zeros((n, 3, 3))
        R = np.full((n, 3, 3), np.nan)
        Q = np.zeros((n, 3, 3))
        M[mask] = P_blocks - PA3 @ C @ np.swapaxes(PA3, 1, 2)
        R[mask] = np.eye(3) - A_f.reshape(-1, 3, 7) @ C @ np.swapaxes(PA3, 1, 2)
        Q[mask] = fit.residual_covariance
        if o.size:
            V_of = V_all[np.ix_(o, f)]
            X = scipy.linalg.cho_solve(factor, V_of.T).T  # V_of V_ff^-1
            B = (A_o - X @ A_f) @ C @ PA.T + X
            d[~mask] -= (X @ d[mask].reshape(-1)).reshape(-1, 3)
            cov_o = V_all[np.ix_(o, o)] - B @ V_of.T - V_of @ B.T + B @ V_all[np.ix_(f, f)] @ B.T
            Q[~mask] = blocks_of(0.5 * (cov_o + cov_o.T))
            M[~mask] = np.linalg.pinv(Q[~mask], hermitian=True)
            g[~mask] = np.einsum("nij,nj->ni", M[~mask], d[~mask])
        return Q, g, M, R

    def critical_two_j(self, dof: int) -> float:
        """The largest 2J that passes :meth:`test` at ``dof``."""
        o = self.options
        return critical_two_j(
            dof,
            alpha=o.alpha,
            variance_known=o.variance_known,
            prior_variance=o.prior_variance,
            prior_dof=np.inf if o.prior_dof is None else o.prior_dof,
        )

    def usable(self, mask: BoolArray) -> bool:
        """At least 3 stations, not collinear (a rigid/similarity fit is determined)."""
        return bool(usable(self.src, mask, self.options.model))

    def result(self, stable: BoolArray, history: list[str], decided: bool) -> DeformationResult:
        fit = self.fit(stable)
        gt = self.test(fit)
        st = self.station_tests(stable, fit)
        enough = np.asarray(stable.sum() - 1 >= MIN_STATIONS)
        arrays = station_arrays(stable, enough, self.axes[0], st, self.options.alpha)
        if not gt.passed and decided:
            decided = False
            history.append(UNDECIDABLE)
        return DeformationResult(
            stable_ids=tuple(s for s, m in zip(self.ids, stable, strict=True) if m),
            moved_ids=tuple(s for s, m in zip(self.ids, stable, strict=True) if not m),
            similarity=fit,
            global_test=gt,
            stations=arrays.records(self.ids, stable),
            decided=decided,
            history=tuple(history),
            options=self.options,
            axes=self.axes[1],
        )


UNDECIDABLE = "the global test fails on the final stable set: undecidable."
"""The last decision of an analysis whose final stable set fails the global test."""


@dataclass(frozen=True)
class StationArrays:
    """The figures of :class:`StationRecord` for every station (..., n): the same names,
    shapes and units, with the stations (and epochs, for a batch) on the leading axes."""

    displacement_ecef_m: FloatArray
    displacement_enu_m: FloatArray
    covariance_enu_m2: FloatArray
    sigma_enu_m: FloatArray
    statistic: FloatArray
    dof: FloatArray
    p_value: FloatArray
    significant: BoolArray
    w_enu: FloatArray
    redundancy_enu: FloatArray
    mdb_enu_m: FloatArray
    motion_enu_m: FloatArray
    motion_covariance_enu_m2: FloatArray
    motion_sigma_enu_m: FloatArray

    @classmethod
    def empty(cls, *shape: int) -> StationArrays:
        """NaN figures (and no significance) for stations on the leading axes ``shape``
        (e.g. epochs, stations), to fill in."""
        return cls(
            **{
                f: np.zeros(shape, dtype=bool)
                if trailing is None
                else np.full((*shape, *trailing), np.nan)
                for f, trailing in _TRAILING.items()
            }
        )

    def __getitem__(self, index: Any) -> StationArrays:
        """The arrays at ``index`` of their leading axis (an epoch of a batch, or a
        selection of epochs or stations)."""
        return StationArrays(**{f: getattr(self, f)[index] for f in STATION_FIELDS})

    def records(self, ids: Sequence[str], stable: BoolArray) -> tuple[StationRecord, ...]:
        """The records of the stations ``ids`` (n,), whose arrays these are."""
        ellipses = horizontal_ellipses(self.covariance_enu_m2)
        # the scalars as Python floats, once for all stations; the loop only hands out rows
        scalars = ("statistic", "dof", "p_value", "significant")
        columns = {
            f: getattr(self, f).tolist() if f in scalars else getattr(self, f)
            for f in STATION_FIELDS
        }
        return tuple(
            StationRecord(
                id=sid,
                stable=bool(stable[a]),
                moved=not stable[a],
                ellipse=ellipses[a],
                **{f: v[a] for f, v in columns.items()},
            )
            for a, sid in enumerate(ids)
        )


STATION_FIELDS = tuple(f.name for f in fields(StationArrays))
"""The names of :class:`StationArrays`' arrays (those of :class:`StationRecord`'s figures)."""
_TRAILING: dict[str, tuple[int, ...] | None] = {
    "displacement_ecef_m": (3,),
    "displacement_enu_m": (3,),
    "covariance_enu_m2": (3, 3),
    "sigma_enu_m": (3,),
    "statistic": (),
    "dof": (),
    "p_value": (),
    "significant": None,  # bool
    "w_enu": (3,),
    "redundancy_enu": (3,),
    "mdb_enu_m": (3,),
    "motion_enu_m": (3,),
    "motion_covariance_enu_m2": (3, 3),
    "motion_sigma_enu_m": (3,),
}
"""Each array's shape after the stations' axes (None: a bool flag)."""


def station_arrays(
    stable: BoolArray, enough: BoolArray, enu: FloatArray, st: StationParts, alpha: float
) -> StationArrays:
    """The records' arrays of the stations of ``st`` (any leading axes, as
    :func:`in_reporting_axes` takes them; ``st.tests`` over the same axes)."""
    d_enu, q_enu, m_enu, mq_enu = in_reporting_axes(stable, enough, enu, st.d, st.Q, st.M, st.g)
    t = st.tests
    return StationArrays(
        displacement_ecef_m=st.d,
        displacement_enu_m=d_enu,
        covariance_enu_m2=q_enu,
        sigma_enu_m=_sigmas(q_enu),
        statistic=t.statistic,
        dof=t.dof,
        p_value=t.p_value,
        significant=t.p_value < alpha,
        w_enu=t.w_enu,
        redundancy_enu=t.redundancy_enu,
        mdb_enu_m=t.mdb_enu_m,
        motion_enu_m=m_enu,
        motion_covariance_enu_m2=mq_enu,
        motion_sigma_enu_m=_sigmas(mq_enu),
    )


def _sigmas(cov: FloatArray) -> FloatArray:
    """Standard deviations (..., 3) of covariances (..., 3, 3)."""
    return np.sqrt(np.clip(np.diagonal(cov, axis1=-2, axis2=-1), 0, None))


def usable(src: FloatArray, mask: BoolArray, model: TransformModel) -> BoolArray:
    """Whether the stations in ``mask`` (..., n) of ``src`` (..., n, 3), m, determine a fit:
    at least 3, and not collinear unless the model is a translation (any leading axes)."""
    count = mask.sum(axis=-1)
    if model == "translation":
        return np.asarray(count >= MIN_STATIONS)
    w = mask[..., None]
    mean = np.where(w, src, 0.0).sum(axis=-2) / np.maximum(count, 1)[..., None]
    sv = np.linalg.svd(np.where(w, src - mean[..., None, :], 0.0), compute_uv=False)
    return np.asarray((count >= MIN_STATIONS) & (sv[..., 1] > 1e-9 * sv[..., 0]))


def bias_information(
    fitted: BoolArray, W: FloatArray, Q: FloatArray, d: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``g``, ``M`` and ``R`` of :func:`point_tests` from per-station blocks (any leading
    axes): in the fit ``g = W e``, ``M = W Q W``, outside ``M = Q^+`` and ``g = M d``;
    ``R = Q W``. ``W`` (m^-2) is the inverse of the combined covariance ``V``, ``Q`` (m^2)
    the covariance of ``d`` (m), ``fitted`` (..., n) bool."""
    M = W @ Q @ W
    M[~fitted] = np.linalg.pinv(Q[~fitted], hermitian=True)
    g = np.einsum("...ij,...j->...i", np.where(fitted[..., None, None], W, M), d)
    return g, M, Q @ W


def in_reporting_axes(
    stable: BoolArray,
    enough: BoolArray,
    enu: FloatArray,
    d: FloatArray,
    Q: FloatArray,
    M: FloatArray,
    g: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The displacement, the motion and their covariances in the reporting axes (any
    leading axes: ``stable`` (..., n), ``enough`` (...) bool, ``enu`` (..., n, 3, 3)).

    Motion: relative to the similarity of the other stable stations. Outside the fit it
    is the prediction displacement ``d``; inside, the estimate of a bias at the station,
    ``M^+ g`` with covariance ``M^+`` (blocks: the deletion residual ``V Q^+ e`` and
    ``V Q^+ V``; exact for the linearised model), which the redundancy does not shrink as
    it shrinks the fitted residual. Where the others are too few to determine the
    similarity (not ``enough``), the fitted residual is all there is.
    """
    motion, motion_cov = d.copy(), Q.copy()
    inside = stable & enough[..., None]
    M_plus = np.linalg.pinv(M[inside], hermitian=True)
    motion[inside] = np.einsum("nij,nj->ni", M_plus, g[inside])
    motion_cov[inside] = M_plus
    Et = np.swapaxes(enu, -1, -2)
    return (
        np.einsum("...ij,...j->...i", enu, d),
        enu @ Q @ Et,
        np.einsum("...ij,...j->...i", enu, motion),
        enu @ motion_cov @ Et,
    )


def describe_test(gt: GlobalTest, n: int) -> str:
    verdict = "passes" if gt.passed else "fails"
    return (
        f"{n} stations: global test {gt.distribution} = {gt.statistic:.3f}, "
        f"p = {gt.p_value:.3g} {verdict} (alpha {gt.alpha:g})"
    )


def excluded(station: str, p_value: float) -> str:
    """The decision of an exclusion round that takes ``station`` out."""
    return f"exclude {station} (station test p = {p_value:.3g}, the smallest)."


def cannot_exclude(station: str) -> str:
    """The decision of an exclusion round that would leave too few stations."""
    return (
        f"cannot exclude {station}: fewer than {MIN_STATIONS} non-collinear stations would "
        "remain; the network cannot be decided."
    )


TIE_RTOL = 1e-9
"""Station-test p-values within this relative distance of each other count as tied."""


def _exclusion(ctx: _Context, fit: SimilarityResult) -> tuple[BoolArray, list[str], bool]:
    mask = np.ones(len(ctx.ids), dtype=bool)
    history: list[str] = []
    while True:
        check_budget()
        gt = ctx.test(fit)
        history.append(describe_test(gt, int(mask.sum())))
        if gt.passed:
            return mask, history, True
        tests = ctx.station_tests(mask, fit).tests
        p = np.where(mask, tests.p_value, np.inf)
        # p-values equal to rounding are a tie (with 3 stations every station test is the
        # whole 2J): the first of them in input order, not whichever rounding favours
        smallest = int(np.argmin(p))  # a NaN test (no redundancy) first, as argmin gives
        tied = p <= p[smallest] * (1.0 + TIE_RTOL)
        worst = int(np.argmax(tied)) if tied.any() else smallest
        trial = mask.copy()
        trial[worst] = False
        if not ctx.usable(trial):
            history.append(cannot_exclude(ctx.ids[worst]))
            return mask, history, False
        history.append(excluded(ctx.ids[worst], p[worst]))
        mask = trial
        fit = ctx.fit(mask)


def _robust(ctx: _Context) -> tuple[BoolArray, list[str], bool]:
    n = len(ctx.ids)
    everything = np.ones(n, dtype=bool)
    weights = np.ones(n)
    k = float(np.sqrt(stats.chi2.ppf(1 - ctx.options.alpha, 3)))
    history = []
    iteration = 0
    for iteration in range(1, ROBUST_MAX_ITER + 1):  # noqa: B007 (reported below)
        check_budget()
        fit = ctx.fit(everything, weights)
        S = fit.scale * fit.rotation_matrix
        d = ctx.tgt - fit.transform(ctx.src)
        V = S @ ctx.covs.source @ S.T + ctx.covs.target  # per-station norms: the blocks
        norm = np.sqrt(np.einsum("ni,nij,nj->n", d, inverse_spd(V, ids=ctx.ids), d))
        new = np.minimum(1.0, k / np.maximum(norm, 1e-300))
        if np.allclose(new, weights, rtol=0, atol=1e-6):
            break
        weights = new
    history.append(
        f"robust (Huber, k = {k:.3f}) reweighting settled after {iteration} iterations; "
        f"down-weighted: {[s for s, w in zip(ctx.ids, weights, strict=True) if w < 1]}."
    )
    candidates = weights < 1.0
    mask = everything.copy()
    if candidates.any():
        core = ~candidates
        if ctx.usable(core):
            fit = ctx.fit(core)
            tests = ctx.station_tests(core, fit).tests
            level = (
                ctx.options.alpha / n
            )  # Bonferroni: every station is tested, keep the family rate
            moved = candidates & (tests.p_value < level)
            mask = ~moved
            for a in np.flatnonzero(moved):
                history.append(
                    f"exclude {ctx.ids[a]} (down-weighted, displacement test "
                    f"p = {tests.p_value[a]:.3g} < alpha/n = {level:.3g})."
                )
        else:
            history.append("the stations with full weight are too few to decide.")
            return mask, history, False
    gt = ctx.test(ctx.fit(mask))
    history.append(describe_test(gt, int(mask.sum())))
    return mask, history, gt.passed


def _combinatorial(ctx: _Context) -> tuple[BoolArray, list[str], bool]:
    """The largest subset that passes the global test, ties broken by the smallest J.

    Exact, with pruning: the minimum J of a subset never exceeds that of a superset
    (a minimum over fewer non-negative terms; with full covariances the marginal
    Mahalanobis norm of a sub-vector is at most the joint one, the Schur complement
    being positive), so a triple whose 2J already exceeds the critical value at some
    size rules out every subset of that size that contains it. The sizes near n are
    searched directly; before the first size with at least C(n, 3) subsets the
    triples are fitted, and from then on a subset is fitted only when none of its
    triples rules it out.
    """
    n = len(ctx.ids)
    if n > COMBINATORIAL_MAX_STATIONS:
        raise OptionError(
            f"detection: the combinatorial search is limited to "
            f"{COMBINATORIAL_MAX_STATIONS} stations (got {n}); use 'exclusion' or 'robust'."
        )
    n_params = N_PARAMETERS[ctx.options.model]
    count = 0

    def fitted(subset: tuple[int, ...]) -> SimilarityResult | None:
        nonlocal count
        mask = np.zeros(n, dtype=bool)
        mask[list(subset)] = True
        if not ctx.usable(mask):
            return None
        if count >= COMBINATORIAL_MAX_FITS:
            raise OptionError(
                f"detection: the combinatorial search of {n} stations needs more than "
                f"{COMBINATORIAL_MAX_FITS} fits here (no large subset is congruent); "
                "use 'exclusion' or 'robust'."
            )
        count += 1
        try:
            return ctx.fit(mask)
        except DegenerateGeometryError:
            return None

    triple_fits: dict[int, SimilarityResult] = {}  # bitmask -> fit, once the whole set fails
    history = []
    for size in range(n, MIN_STATIONS - 1, -1):
        # the triples cost C(n, 3) fits: worth it once a size has as many subsets
        if not triple_fits and comb(n, size) >= comb(n, MIN_STATIONS):
            triple_fits = {
                sum(1 << a for a in t): fit
                for t in combinations(range(n), MIN_STATIONS)
                if (fit := fitted(t)) is not None
            }
        limit = ctx.critical_two_j(3 * size - n_params)
        ruling = [bits for bits, fit in triple_fits.items() if 2 * fit.cost > limit]
        best: tuple[float, tuple[int, ...]] | None = None
        passing = ruled_out = 0
        for subset in combinations(range(n), size):
            check_budget()
            bits = sum(1 << a for a in subset)
            if any(t & bits == t for t in ruling):
                ruled_out += 1
                continue
            fit = triple_fits.get(bits) if size == MIN_STATIONS else fitted(subset)
            if fit is not None and ctx.test(fit).passed:
                passing += 1
                if best is None or fit.cost < best[0]:
                    best = (fit.cost, subset)
        pruned = f" ({ruled_out} ruled out by a triple)" if ruled_out else ""
        if best is not None:
            history.append(
                f"{passing} subsets of {size} stations pass the global test{pruned}; the "
                f"one with the smallest J is taken ({count} fits in all)."
            )
            mask = np.zeros(n, dtype=bool)
            mask[list(best[1])] = True
            return mask, history, True
        history.append(f"no subset of {size} stations passes the global test{pruned}.")
    history.append("no subset of 3 or more stations passes: the network cannot be decided.")
    return np.ones(n, dtype=bool), history, False
