"""The deformation analysis of many epochs at once (a monitoring backfill, a Monte Carlo).

:func:`analyze_deformation_batch` runs :func:`~geodesy.deformation.analyze_deformation`
on ``B`` epoch pairs of the same ``n`` stations as arrays with a leading batch axis: the
fits (:func:`geodesy.similarity.batch.fit_batch`), the global tests, the station tests and
the stable-point search go over every epoch still searching in one vectorised pass per
round. The detection ``"exclusion"`` takes one station per round out of every epoch whose
global test fails, as the single analysis does; ``"none"`` only tests. Its decisions and
figures are those of the single analysis (tested), and :meth:`DeformationBatch.result`
gives an epoch's full :class:`~geodesy.deformation.DeformationResult`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from geodesy import packed
from geodesy._typing import BoolArray, FloatArray
from geodesy.budget import check_budget
from geodesy.covariance import EpochCovariances
from geodesy.deformation.analysis import analyze_deformation
from geodesy.deformation.decisions import UNDECIDABLE, cannot_exclude, describe_test, excluded
from geodesy.deformation.detection import TIE_RTOL
from geodesy.deformation.results import STATION_FIELDS, DeformationResult, StationArrays
from geodesy.deformation.station_tests import (
    MIN_STATIONS,
    StationParts,
    bias_information,
    station_arrays,
    usable,
)
from geodesy.deformation.statistics import (
    GlobalTests,
    global_test_settings,
    global_tests,
    point_tests,
)
from geodesy.exceptions import InputShapeError, OptionError
from geodesy.frames import LocalAxes, local_axes_of_epochs
from geodesy.limits import MAX_COORDINATE
from geodesy.options import AnalysisOptions, EstimationOptions
from geodesy.similarity.batch import batch_runs, chunks, stacked_inputs
from geodesy.similarity.batch_fit import BatchFit, fit_batch
from geodesy.similarity.batch_result import PerProblem, SimilarityBatch, concatenate
from geodesy.similarity.estimate import result_at

BATCH_DETECTIONS = ("exclusion", "none")
"""The stable-point searches :func:`analyze_deformation_batch` runs."""


def batch_analysis_runs(options: AnalysisOptions) -> bool:
    """Whether :func:`analyze_deformation_batch` runs with ``options`` (else it refuses)."""
    return (
        options.detection in BATCH_DETECTIONS
        and options.method != "isotropic"
        and batch_runs(options.estimation)
    )


@dataclass(frozen=True)
class DeformationBatch(PerProblem):
    """The analyses of ``B`` epochs of the same stations (NaN figures where ``errors``
    names an epoch).

    Attributes
    ----------
    ids : tuple of str
        The ``n`` stations, in the order of the arrays.
    stable : (B, n) ndarray of bool
        The stable set each epoch's final similarity is fitted to.
    decided : (B,) ndarray of bool
        False where the global test still fails with the minimum of stations left.
    history : tuple of tuple of str
        The decisions of each epoch, as :attr:`DeformationResult.history`.
    errors : tuple of (str or None)
        Why an epoch has no analysis (None where it has one).
    similarity : SimilarityBatch
        The similarity fitted to each stable set.
    global_test : GlobalTests
        Of those fits.
    stations : StationArrays
        Every figure of the station records (:class:`StationRecord`) as (B, n, ...)
        arrays: displacements, motions and their covariances in the reporting axes (m,
        m^2), the station tests, w-tests, redundancies and MDBs.
    axes : tuple of {"enu", "xyz"}
        The reporting axes of each epoch (:func:`geodesy.frames.local_axes`).
    options : AnalysisOptions
    """

    ids: tuple[str, ...]
    stable: BoolArray
    decided: BoolArray
    history: tuple[tuple[str, ...], ...]
    errors: tuple[str | None, ...]
    similarity: SimilarityBatch
    global_test: GlobalTests
    stations: StationArrays
    axes: tuple[LocalAxes, ...]
    options: AnalysisOptions
    # the inputs (source, target, source_cov, target_cov) and the final fits' internal
    # state, for result()
    _inputs: tuple[FloatArray, ...] = field(repr=False, compare=False)
    _fits: _FitState = field(repr=False, compare=False)

    @property
    def moved(self) -> BoolArray:
        """(B, n) bool: the stations the detection took out of each epoch's stable set."""
        return ~self.stable

    def result(self, b: int) -> DeformationResult:
        """The :class:`DeformationResult` of epoch ``b``, as :func:`analyze_deformation`
        gives it: its similarity built from the batch's estimate (the model evaluated
        once at it, no iteration), its arrays from :attr:`stations`. An epoch in
        ``errors`` is analysed alone, which raises the library's error for it."""
        if self.errors[b] is not None:
            src, tgt, cs, ct = (a[b] for a in self._inputs)
            return analyze_deformation(src, tgt, cs, ct, ids=self.ids, options=self.options)
        stable = self.stable[b]
        # the inputs as the batch validated them (the checks of analyze_deformation)
        src, tgt, cs, ct = (a[b][stable] for a in self._inputs)
        fit = result_at(
            src,
            tgt,
            EpochCovariances(cs, ct),
            self._fits.estimation,
            self._fits.theta[b],
            self._fits.theta_covariance[b],
            int(self.similarity.iterations[b]),
            self._fits.cost_trace[b],
            [i for i, m in zip(self.ids, stable, strict=True) if m],
        )
        return DeformationResult(
            ids=self.ids,
            stable=stable.copy(),
            similarity=fit,
            global_test=self.global_test.at(b),
            arrays=self.stations[b],
            decided=bool(self.decided[b]),
            history=self.history[b],
            options=self.options,
            axes=self.axes[b],
        )


@dataclass(frozen=True)
class _FitState:
    """The internal state of each epoch's final fit (:class:`BatchFit`'s units)."""

    theta: FloatArray  # (B, 7)
    theta_covariance: FloatArray  # (B, 7, 7)
    cost_trace: tuple[tuple[float, ...], ...]
    estimation: EstimationOptions  # the analysis options' (built once)


def analyze_deformation_batch(
    sources: ArrayLike,
    targets: ArrayLike,
    source_covs: ArrayLike,
    target_covs: ArrayLike,
    *,
    ids: Sequence[str] | None = None,
    options: AnalysisOptions | None = None,
) -> DeformationBatch:
    """:func:`geodesy.analyze_deformation` of ``B`` epoch pairs of the same stations.

    Parameters
    ----------
    sources, targets : (B, n, 3) array_like
        ECEF coordinates of epoch 1 ("from", e.g. the reference or its expected positions
        at each epoch) and epoch 2 ("to") of each pair (m), stations in the same order.
    source_covs, target_covs : (B, n, 3, 3) array_like
        Per-station covariances (m^2).
    ids : sequence of str, optional
        The ``n`` station ids (default ``"0"``, ``"1"``, ...).
    options : AnalysisOptions, optional
        As for :func:`geodesy.analyze_deformation`, with a detection of
        :data:`BATCH_DETECTIONS` and an estimation :func:`estimate_similarity_batch` runs
        other than ``"isotropic"`` (:func:`batch_analysis_runs`).

    Returns
    -------
    DeformationBatch
        Equal to looping :func:`geodesy.analyze_deformation` over the epochs (the same
        stable sets and histories, the figures to 1e-9 relative, tested); an epoch that
        would raise has an error message.

    Raises
    ------
    InputShapeError
        Shapes that do not stack, or ids not unique or not one per station.
    OptionError
        Options the batch does not run.

    See Also
    --------
    analyze_deformation
        One epoch pair, every detection.
    estimate_similarity_batch
        The similarities alone.
    """
    opts = options or AnalysisOptions()
    if not batch_analysis_runs(opts):
        raise OptionError(
            f"analyze_deformation_batch: runs the detections {BATCH_DETECTIONS} with the "
            "estimation of estimate_similarity_batch (not 'isotropic'); got detection "
            f"{opts.detection!r}, method {opts.method!r}, conditioning {opts.conditioning}, "
            f"centre {opts.centre}."
        )
    src, tgt, cs, ct = stacked_inputs(
        sources, targets, source_covs, target_covs, "analyze_deformation_batch"
    )
    B, n = src.shape[:2]
    names = tuple(ids) if ids is not None else tuple(str(i) for i in range(n))
    if len(names) != n or len(set(names)) != n:
        raise InputShapeError("analyze_deformation_batch: ids must be unique, one per station.")
    parts = [_Search(src[k], tgt[k], cs[k], ct[k], names, opts) for k in chunks(B, n)]
    for part in parts:
        part.run()
    return _collect(parts, names, opts, (src, tgt, cs, ct))


_TESTS = ("statistic", "dof", "critical_value", "p_value", "passed", "variance_factor")


class _Search:
    """The stable-point search of a chunk of epochs, round by round: every epoch still
    searching is fitted and tested in one pass; those whose global test passes, or that
    cannot lose a station, keep that round's figures."""

    def __init__(self, src, tgt, cs, ct, names: tuple[str, ...], opts: AnalysisOptions) -> None:
        B, n = src.shape[:2]
        self.src, self.tgt, self.cs, self.ct = src, tgt, cs, ct
        self.rows = packed.pack(cs), packed.pack(ct)  # (6, B, n) each, m^2: every round's V
        self.names, self.opts = names, opts
        self.enu, self.axes = local_axes_of_epochs(src)
        self.mask = np.ones((B, n), dtype=bool)
        self.decided = np.ones(B, dtype=bool)
        self.history: list[list[str]] = [[] for _ in range(B)]
        self.errors: list[str | None] = [None] * B
        self.stations = StationArrays.empty(B, n)  # filled as each epoch's search ends
        self.tests: dict[str, NDArray[Any]] = {f: np.full(B, np.nan) for f in _TESTS}
        self.tests["dof"] = np.zeros(B, dtype=np.int64)
        self.tests["passed"] = np.zeros(B, dtype=bool)
        self.theta = np.full((B, 7), np.nan)
        self.theta_covariance = np.full((B, 7, 7), np.nan)
        self.cost_trace: list[tuple[float, ...]] = [()] * B
        self.fits: list[tuple[Any, SimilarityBatch]] = []  # (epochs, their final fits)
        huge = np.abs(np.concatenate([src, tgt], axis=1)).max(axis=(1, 2)) > MAX_COORDINATE
        for b in np.flatnonzero(huge).tolist():  # what validate_points refuses (NaN: fit_batch)
            self.errors[b] = f"a coordinate exceeds {MAX_COORDINATE:g} in magnitude"

    def run(self) -> None:
        """Search until every epoch has its stable set (or an error)."""
        o = self.opts
        active = np.array([e is None for e in self.errors])
        while active.any():
            check_budget()
            idx = np.flatnonzero(active)
            fit = fit_batch(
                self.src[idx],
                self.tgt[idx],
                self.cs[idx],
                self.ct[idx],
                self.mask[idx],
                o.estimation,
            )
            for k, why in enumerate(fit.estimate.errors):
                if why is not None:
                    self.errors[idx[k]] = why
            ok = fit.estimate.ok
            if not ok.any():  # every fit failed: nothing to test (the values are NaN)
                break
            gt = global_tests(2 * fit.estimate.cost, fit.estimate.dof, **global_test_settings(o))
            counts = self.mask[idx].sum(axis=1).tolist()
            for k in np.flatnonzero(ok).tolist():
                self.history[idx[k]].append(describe_test(gt.at(k), counts[k]))
            stations = self._station_arrays(idx, fit)
            final = ~ok | gt.passed | (o.detection == "none")
            final |= self._exclude(idx, ~final, stations.p_value)
            self._keep(idx, np.flatnonzero(final & ok), fit, gt, stations)
            active[idx[final]] = False
        for b in np.flatnonzero(self.decided & ~self.tests["passed"]).tolist():
            if self.errors[b] is None:  # "none" keeps every station: the test may fail
                self.decided[b] = False
                self.history[b].append(UNDECIDABLE)

    def _exclude(self, idx, failing: BoolArray, p_value: FloatArray) -> BoolArray:
        """Take the worst station out of each failing epoch ``idx[failing]``: the smallest
        p-value, the first of ties in input order (as the single analysis chooses; a NaN
        first, as argmin gives). Returns the epochs (over ``idx``) that cannot lose one."""
        rows = np.flatnonzero(failing)
        mask = self.mask[idx[rows]]
        p = np.where(mask, p_value[rows], np.inf)
        smallest = np.argmin(p, axis=1)
        order = np.arange(rows.size)
        tied = p <= (p[order, smallest] * (1.0 + TIE_RTOL))[:, None]
        worst = np.where(tied.any(axis=1), np.argmax(tied, axis=1), smallest)
        mask[order, worst] = False
        can = usable(self.src[idx[rows]], mask, self.opts.model)
        for j, b in enumerate(idx[rows].tolist()):
            station = self.names[worst[j]]
            if can[j]:
                self.history[b].append(excluded(station, p[j, worst[j]]))
            else:
                self.history[b].append(cannot_exclude(station))
                self.decided[b] = False
        self.mask[idx[rows[can]]] = mask[can]
        stuck = np.zeros(idx.size, dtype=bool)
        stuck[rows[~can]] = True
        return stuck

    def _station_arrays(self, idx, fit: BatchFit) -> StationArrays:
        """Every station of the epochs ``idx`` against their fits, as
        :meth:`_Context.station_tests` (blocks) and :meth:`_Context.result` compute them."""
        o = self.opts
        src, tgt, mask = self.src[idx], self.tgt[idx], self.mask[idx]
        est = fit.estimate
        moved = src + src @ np.swapaxes(fit.s_minus_i, 1, 2) + est.parameters[:, None, :3]
        d = np.where(mask[..., None], fit.residuals_m, tgt - moved)  # as SimilarityResult.transform
        S = fit.s_minus_i + np.eye(3)
        V_rows = packed.congruence(S, self.rows[0][:, idx]) + self.rows[1][:, idx]
        V = packed.unpack(V_rows)
        inside = mask[..., None, None]
        Q = np.where(inside, V - fit.residual_spread(), V + fit.prediction_spread(src))
        g, M, R = bias_information(mask, packed.unpack(packed.inverse(V_rows)[0]), Q, d)
        B, n = mask.shape
        flat = point_tests(
            d.reshape(B * n, 3),
            Q.reshape(B * n, 3, 3),
            g.reshape(B * n, 3),
            M.reshape(B * n, 3, 3),
            R.reshape(B * n, 3, 3),
            self.enu[idx].reshape(B * n, 3, 3),
            fitted=mask.reshape(B * n),
            two_j=np.repeat(2 * est.cost, n),
            dof=np.repeat(est.dof, n),
            alpha=o.alpha,
            power=o.power,
            variance_known=o.variance_known,
        )
        tests = flat.reshaped(B, n)
        enough = mask.sum(axis=1) - 1 >= MIN_STATIONS
        return station_arrays(
            mask, enough, self.enu[idx], StationParts(d, Q, g, M, R, tests), o.alpha
        )

    def _keep(self, idx, rows, fit: BatchFit, gt: GlobalTests, stations: StationArrays) -> None:
        """Keep the figures of the epochs ``idx[rows]``, whose search ends this round."""
        epochs = idx[rows]
        for f in STATION_FIELDS:
            getattr(self.stations, f)[epochs] = getattr(stations, f)[rows]
        for f in _TESTS:
            self.tests[f][epochs] = getattr(gt, f)[rows]
        self.theta[epochs] = fit.theta[rows]
        self.theta_covariance[epochs] = fit.theta_covariance[rows]
        for b, k in zip(epochs.tolist(), rows.tolist(), strict=True):
            self.cost_trace[b] = tuple(fit.cost_trace[k, : fit.estimate.iterations[k] + 1].tolist())
        self.fits.append((epochs, fit.estimate.take(rows)))

    def similarity(self) -> SimilarityBatch:
        """The final fit of every epoch, in order (an error row where it failed)."""
        failed = [b for b, e in enumerate(self.errors) if e is not None]
        errors = SimilarityBatch.of([self.errors[b] or "" for b in failed])
        epochs = np.concatenate([e for e, _ in self.fits] + [np.array(failed, dtype=int)])
        out = concatenate([f for _, f in self.fits] + [errors])
        return out.take(np.argsort(epochs, kind="stable"))


def _collect(
    parts: list[_Search], names: tuple[str, ...], opts: AnalysisOptions, inputs
) -> DeformationBatch:
    """One batch of the chunks' searches, in order."""

    def joined(values: list[NDArray[Any]]) -> NDArray[Any]:
        return np.concatenate(values) if len(values) > 1 else values[0]

    tests = {f: joined([p.tests[f] for p in parts]) for f in _TESTS}
    stations = {f: joined([getattr(p.stations, f) for p in parts]) for f in STATION_FIELDS}
    similarities = [p.similarity() for p in parts]
    return DeformationBatch(
        ids=names,
        stable=joined([p.mask for p in parts]),
        decided=joined([p.decided for p in parts]),
        history=tuple(tuple(h) for p in parts for h in p.history),
        errors=tuple(e for p in parts for e in p.errors),
        similarity=similarities[0] if len(parts) == 1 else concatenate(similarities),
        global_test=GlobalTests(**tests, alpha=opts.alpha, prior_dof=_prior_dof(opts)),
        stations=StationArrays(**stations),
        axes=tuple(a for p in parts for a in p.axes),
        options=opts,
        _inputs=inputs,
        _fits=_FitState(
            joined([p.theta for p in parts]),
            joined([p.theta_covariance for p in parts]),
            tuple(t for p in parts for t in p.cost_trace),
            opts.estimation,
        ),
    )


def _prior_dof(opts: AnalysisOptions) -> float | None:
    """The F form's ``f0`` of the global tests, None for the chi^2 form."""
    relative = not opts.variance_known and opts.prior_dof is not None
    return float(opts.prior_dof) if relative and opts.prior_dof is not None else None
