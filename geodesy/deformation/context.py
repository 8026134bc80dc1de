"""The fitting context of one analysis: its inputs, the fits of station subsets (kept),
the global test and the station tests of a fit, and the result of a stable set."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.linalg

from geodesy._typing import BoolArray, FloatArray
from geodesy.covariance import CombinedCovariance, EpochCovariances, blocks_of, inverse_spd
from geodesy.deformation.decisions import UNDECIDABLE
from geodesy.deformation.results import DeformationResult
from geodesy.deformation.station_tests import (
    MIN_STATIONS,
    StationParts,
    bias_information,
    station_arrays,
    usable,
)
from geodesy.deformation.statistics import (
    GlobalTest,
    critical_two_j,
    global_test,
    global_test_settings,
    point_tests,
)
from geodesy.frames import LocalAxes, local_axes
from geodesy.options import AnalysisOptions, EstimationOptions
from geodesy.similarity import SimilarityResult
from geodesy.similarity.estimate import estimate_validated

CONTEXT = "analyze_deformation: "
"""What the errors of an analysis start with: the function the user called."""


@dataclass
class FitContext:
    """One analysis's inputs (validated), its options, and the fits of the station subsets
    its search tried (kept by mask): what the detection strategies
    (:mod:`geodesy.deformation.detection`) work on."""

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
        return estimate_validated(
            self.src[mask], self.tgt[mask], covs, self.estimation, ids, CONTEXT
        )

    def test(self, fit: SimilarityResult) -> GlobalTest:
        """The global test of ``fit`` with the analysis's options."""
        return global_test(2 * fit.cost, fit.dof, **global_test_settings(self.options))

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
        return critical_two_j(dof, **global_test_settings(self.options))

    def usable(self, mask: BoolArray) -> bool:
        """At least 3 stations, not collinear (a rigid/similarity fit is determined)."""
        return bool(usable(self.src, mask, self.options.model))

    def result(self, stable: BoolArray, history: list[str], decided: bool) -> DeformationResult:
        """The result of the search's ``stable`` set: its fit, global test and station
        records; undecidable when the final set fails the global test."""
        fit = self.fit(stable)
        gt = self.test(fit)
        st = self.station_tests(stable, fit)
        enough = np.asarray(stable.sum() - 1 >= MIN_STATIONS)
        arrays = station_arrays(stable, enough, self.axes[0], st, self.options.alpha)
        if not gt.passed and decided:
            decided = False
            history.append(UNDECIDABLE)
        return DeformationResult(
            ids=self.ids,
            stable=stable.copy(),
            similarity=fit,
            global_test=gt,
            arrays=arrays,
            decided=decided,
            history=tuple(history),
            options=self.options,
            axes=self.axes[1],
        )
