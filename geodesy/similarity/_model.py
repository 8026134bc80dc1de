"""The eliminated-nuisance model of seed 001: residuals, weights and cost (eqs. 8-9).

The unknowns are ``theta = (dq, tau)``: the quaternion increment
``dq = q - (1, 0, 0, 0)`` (4) and the conditioned translation ``tau`` (3). The
combined covariance of the residuals is per-station blocks or full
(:mod:`geodesy.similarity._weights`); everything here is written for both.

Seed 001: T. Honda, H. Niitsuma, K. Kanatani, "Optimal computation of 3-D similarity:
Gauss-Newton vs. Gauss-Helmert", IPSJ SIG Technical Report (CVIM), 2011.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from geodesy._typing import FloatArray
from geodesy.conditioning import ConditionedProblem
from geodesy.rotation import (
    IDENTITY_QUATERNION,
    quaternion_derivative_matrices,
    scale_rotation_matrix,
    scale_rotation_minus_identity,
)
from geodesy.similarity._design import Design
from geodesy.similarity._weights import BlockWeights, FactorCache, FullWeights, Weights

_EYE3 = np.eye(3)


@dataclass(frozen=True)
class ModelState:
    """Everything the iterations need at one value of ``theta``.

    Attributes
    ----------
    theta : (7,) ndarray
        ``(dq0, dq1, dq2, dq3, tau_x, tau_y, tau_z)``, conditioned units.
    q : (4,) ndarray
        ``(1, 0, 0, 0) + dq``.
    s_minus_i : (3, 3) ndarray
        ``S - I``.
    residuals : (n, 3) ndarray
        ``e_a = r'_a - S r_a - t`` (eq. 8), conditioned units.
    weights : BlockWeights or FullWeights
        The combined covariance ``V = Cov(e)`` (blocks ``S V[r_a] S^T + V[r'_a]``,
        eq. 12, or full) and solves with it.
    weighted_residuals : (n, 3) ndarray
        ``V^-1 e``.
    cost : float
        ``J = 1/2 e^T V^-1 e`` (eq. 9), dimensionless.
    source : (n, 3) ndarray
        The source positions of the data, conditioned (what :attr:`true_source` corrects).
    """

    theta: FloatArray
    q: FloatArray
    s_minus_i: FloatArray
    residuals: FloatArray
    weights: Weights
    weighted_residuals: FloatArray
    cost: float
    source: FloatArray

    @cached_property
    def source_correction(self) -> FloatArray:
        """``(Sigma S~^T - C) V^-1 e`` (n, 3): the ML true source positions minus the data."""
        return self.weights.source_gain(self.weighted_residuals)

    @cached_property
    def true_source(self) -> FloatArray:
        """ML estimate of the true source positions at the current ``(q, t)`` (eqs. 39, 42):
        ``r0 = r + (Sigma S~^T - C) V^-1 e`` (blocks: ``r0_a = r_a + V[r_a] S^T W_a e_a``),
        conditioned units, (n, 3); computed once per state (the step, the KCR information
        and the residual covariance all use it)."""
        return self.source + self.source_correction

    @property
    def combined_cov(self) -> FloatArray:
        """The (n, 3, 3) diagonal blocks of ``V``."""
        return self.weights.blocks

    @property
    def S(self) -> FloatArray:
        """Scale-rotation matrix ``S`` (3, 3)."""
        return self.s_minus_i + _EYE3

    @property
    def Q(self) -> FloatArray:
        """``Q_i`` matrices (4, 3, 3) of eq. (11) at ``q``."""
        return quaternion_derivative_matrices(self.q)


def evaluate(
    problem: ConditionedProblem,
    theta: FloatArray,
    *,
    ids: Sequence[str] | None = None,
    factors: FactorCache | None = None,
) -> ModelState:
    """Residuals, weights and cost at ``theta`` (eqs. 8, 9, 12); ``factors`` keeps the
    Cholesky factor of a full ``V`` from one evaluation to the next of an iteration."""
    dq, tau = theta[:4], theta[4:]
    q = IDENTITY_QUATERNION + dq
    if problem.exact:
        s_minus_i = scale_rotation_minus_identity(dq)
        # e = d - (S - I) x - tau: every term is of the size of the motion.
        # one product [x, 1] @ [-(S - I)^T; -tau^T]: a (3,) broadcast over (n, 3) costs more
        motion = np.empty((4, 3))
        np.negative(s_minus_i.T, out=motion[:3])
        np.negative(tau, out=motion[3])
        e = problem.source_and_ones @ motion
        e += problem.displacement
        S = s_minus_i + _EYE3
    else:
        # The seed's plain form on raw coordinates: S from eq. (3), e = r' - S r - t.
        S = scale_rotation_matrix(q)
        s_minus_i = S - _EYE3
        e = problem.target - problem.source @ S.T - tau
    W: Weights
    if problem.full is None:
        W = BlockWeights.at(problem.source_rows, problem.target_rows, S, ids)
    else:
        W = FullWeights.at(problem.full, S, FactorCache() if factors is None else factors)
    u = W.solve(e)
    cost = 0.5 * float(np.einsum("ni,ni->", e, u))
    return ModelState(theta, q, s_minus_i, e, W, u, cost, problem.source)


def design(state: ModelState, points: FloatArray) -> Design:
    """The design matrix ``A_a = [U_a, I]`` at ``state``, ``U_a`` built on ``points``
    (n, 3) (eq. 16/31), implicit (:class:`~geodesy.similarity._design.Design`)."""
    return Design.of(state.Q, points)
