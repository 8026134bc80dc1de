"""Covariance of the estimate and its propagation to the reported quantities (NOTES sec. 4).

The estimators work with ``theta = (dq, tau)`` in conditioned units; every
reported quantity is a smooth function of theta, so its covariance is
``G C_theta G^T`` with the Jacobian ``G`` written out below (and checked against
finite differences in the tests).
"""

from __future__ import annotations

import numpy as np

from geodesy import packed
from geodesy._typing import FloatArray
from geodesy.conditioning import ConditionedProblem
from geodesy.covariance import propagate
from geodesy.rotation import RAD2MAS, rotvec_jacobian
from geodesy.similarity._design import Design
from geodesy.similarity._iterate import solve_normal_equations
from geodesy.similarity._model import ModelState, design
from geodesy.similarity._parameters import parameter_basis
from geodesy.similarity._weights import BlockWeights, block_normal

PPB = 1e9


def kcr_covariance(
    information: FloatArray, problem: ConditionedProblem, state: ModelState
) -> FloatArray:
    """``P (P^T N P)^-1 P^T`` (7, 7): KCR bound of the estimated parameters, 0 for fixed ones."""
    return solve_normal_equations(information, np.eye(7), parameter_basis(problem.model, state.q))


def information_matrix(problem: ConditionedProblem, state: ModelState) -> FloatArray:
    """``sum A^T W A`` (7, 7) at ``state``, ``U_a`` on the ML true positions (eqs. 16, 22).

    Its inverse at the optimum is the KCR lower bound of ``theta`` (conditioned
    units), with the covariances taken as absolute.
    """
    return state.weights.normal(design(state, state.true_source))


def isotropic_covariance(
    problem: ConditionedProblem, state: ModelState
) -> tuple[FloatArray, FloatArray]:
    """Sandwich covariance of the unit-weight least-squares estimate (7, 7), and the
    unit-weight normal matrix ``H`` (7, 7) it inverts.

    The closed form of eq. (45) agrees with unit-weight least squares to first
    order, whose covariance under the true (anisotropic) errors is
    ``H^-1 (sum A^T V A) H^-1`` with ``H = sum A^T A`` (both from moments of the
    stations, :func:`~geodesy.similarity._weights.block_normal`: no (n, 3, 7) stack).
    """
    A = design(state, problem.source)
    H, H_inv = _unit_weight(A, problem, state)
    return H_inv @ state.weights.covariance_normal(A) @ H_inv, H


def _unit_weight(
    A: Design, problem: ConditionedProblem, state: ModelState
) -> tuple[FloatArray, FloatArray]:
    """``H = sum A^T A`` (7, 7) and its inverse on the estimated parameters."""
    identity = np.broadcast_to(packed.pack(np.eye(3))[:, None], (6, problem.n))
    H = block_normal(identity, A)
    return H, solve_normal_equations(H, np.eye(7), parameter_basis(problem.model, state.q))


def residual_covariance(
    problem: ConditionedProblem,
    state: ModelState,
    cov_theta: FloatArray,
    method: str,
    scale: float = 1.0,
) -> FloatArray:
    """Per-station blocks (n, 3, 3) of the covariance of the fitted residuals (the diagonal
    blocks of the full ``Q_e`` when ``V`` is full), times ``scale`` (``L^2`` gives m^2;
    1, conditioned units).

    ML (weights ``W = V^-1``): ``V - A Sigma A^T``. Unit-weight least squares
    (``"isotropic"``): the residuals are ``(I - A H^-1 A^T) e``, whose blocks are
    ``V - A H^-1 (V A)^T - (V A) H^-1 A^T + A Sigma A^T`` with the sandwich ``Sigma``.
    """
    if method != "isotropic":
        A = design(state, state.true_source)
        if isinstance(state.weights, BlockWeights):
            rows = state.weights.cov_rows - _fitted_rows(A, cov_theta)
            rows *= scale
            return packed.unpack(rows)
        A_dense = A.dense()
        return scale * (state.combined_cov - A_dense @ cov_theta @ A_dense.swapaxes(1, 2))
    V = state.combined_cov
    A_source = design(state, problem.source)
    A_dense = A_source.dense()
    H_inv = _unit_weight(A_source, problem, state)[1]
    K = A_dense @ H_inv @ np.swapaxes(state.weights.times(A_dense), 1, 2)  # A H^-1 A^T V
    return scale * (V - K - K.swapaxes(1, 2) + A_dense @ cov_theta @ A_dense.swapaxes(1, 2))


def _fitted_rows(A: Design, cov_theta: FloatArray) -> FloatArray:
    """Packed blocks (6, n) of ``A_a C A_a^T`` for ``A_a = [U(p_a), I]``, without the stack.

    ``U C_qq U^T`` is quadratic in ``p`` and ``U C_qt`` linear:
    ``(A C A^T)_rs = sum_km p_k p_m G[k, m, r, s] + sum_k p_k (H + H^T)[k, r, s] + C_tt``
    with ``G = M C_qq M`` and ``H = M C_qt`` (indices of :mod:`._design`).
    """
    M = A.M
    G = np.einsum("kri,ij,msj->kmrs", M, cov_theta[:4, :4], M).reshape(9, 9)
    H = np.einsum("kri,is->krs", M, cov_theta[:4, 4:])
    # pack (k, m) by summing both orders (outer_products keeps one), (r, s) by picking
    G_rows = (packed.EXPAND.T @ G)[:, packed.PACKED]
    H_rows = (H + H.swapaxes(1, 2)).reshape(3, 9)[:, packed.PACKED]
    out = G_rows.T @ packed.outer_products(A.points)
    out += H_rows.T @ A.points.T
    out += packed.pack(cov_theta[4:, 4:])[:, None]
    return out


def parameter_jacobian(problem: ConditionedProblem, state: ModelState) -> FloatArray:
    """``d(tx, ty, tz [m], rx, ry, rz [mas], scale change [ppb]) / d theta`` (7, 7).

    ``t = L tau - (S - I) c`` gives ``dt/ddq_i = -2 Q_i c`` and ``dt/dtau = L I``;
    ``s = |q|^2`` gives ``ds/dq = 2 q``.
    """
    G = np.zeros((7, 7))
    G[0:3, 0:4] = -2.0 * np.einsum("ijk,k->ji", state.Q, problem.centre)
    G[0:3, 4:7] = problem.length * np.eye(3)
    G[3:6, 0:4] = RAD2MAS * rotvec_jacobian(state.q)
    G[6, 0:4] = PPB * 2.0 * state.q
    return G


def centroid_jacobian(
    problem: ConditionedProblem, state: ModelState, centroid: FloatArray
) -> FloatArray:
    """``d(S cbar + t - cbar) / d theta`` (3, 7) for the source centroid ``cbar`` (m).

    The displacement is ``L tau + (S - I)(cbar - c)``.
    """
    G = np.zeros((3, 7))
    G[:, 0:4] = 2.0 * np.einsum("ijk,k->ji", state.Q, centroid - problem.centre)
    G[:, 4:7] = problem.length * np.eye(3)
    return G


def axis_angle_covariance(
    rotvec_mas: FloatArray, rotvec_cov_mas2: FloatArray
) -> tuple[FloatArray, float]:
    """Covariance of the unit axis and sigma of the angle (degrees) from the rotation vector.

    ``angle = |w|``, ``axis = w / |w|``: ``d angle / dw = axis^T`` and
    ``d axis / dw = (I - axis axis^T) / |w|``.
    """
    angle = float(np.linalg.norm(rotvec_mas))
    if angle == 0.0:
        return np.full((3, 3), np.inf), float("inf")
    axis = rotvec_mas / angle
    J_axis = (np.eye(3) - np.outer(axis, axis)) / angle
    sigma_angle_mas = float(np.sqrt(axis @ rotvec_cov_mas2 @ axis))
    return propagate(J_axis, rotvec_cov_mas2), sigma_angle_mas / (RAD2MAS * np.pi / 180.0)
