"""Covariance of the estimate and its propagation to the reported quantities (NOTES sec. 4).

The estimators work with ``theta = (dq, tau)`` in conditioned units; every
reported quantity is a smooth function of theta, so its covariance is
``G C_theta G^T`` with the Jacobian ``G`` written out below (and checked against
finite differences in the tests).
"""

from __future__ import annotations

import numpy as np

from geodesy._typing import FloatArray
from geodesy.conditioning import ConditionedProblem
from geodesy.covariance import propagate
from geodesy.rotation import RAD2MAS, rotvec_jacobian
from geodesy.similarity._iterate import solve_normal_equations
from geodesy.similarity._model import ModelState, design_matrix, normal_matrix, true_source
from geodesy.similarity._parameters import parameter_basis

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
    return state.weights.normal(design_matrix(state, true_source(problem, state)))


def isotropic_covariance(problem: ConditionedProblem, state: ModelState) -> FloatArray:
    """Sandwich covariance of the unit-weight least-squares estimate (7, 7).

    The closed form of eq. (45) agrees with unit-weight least squares to first
    order, whose covariance under the true (anisotropic) errors is
    ``H^-1 (sum A^T V A) H^-1`` with ``H = sum A^T A``.
    """
    A = design_matrix(state, problem.source)
    eye = np.broadcast_to(np.eye(3), (problem.n, 3, 3))
    P = parameter_basis(problem.model, state.q)
    H_inv = solve_normal_equations(normal_matrix(A, eye), np.eye(7), P)
    VA = state.weights.times(A)
    return H_inv @ (A.reshape(-1, 7).T @ VA.reshape(-1, 7)) @ H_inv


def residual_covariance(
    problem: ConditionedProblem, state: ModelState, cov_theta: FloatArray, method: str
) -> FloatArray:
    """Per-station blocks (n, 3, 3) of the covariance of the fitted residuals, conditioned
    units (the diagonal blocks of the full ``Q_e`` when ``V`` is full).

    ML (weights ``W = V^-1``): ``V - A Sigma A^T``. Unit-weight least squares
    (``"isotropic"``): the residuals are ``(I - A H^-1 A^T) e``, whose blocks are
    ``V - A H^-1 (V A)^T - (V A) H^-1 A^T + A Sigma A^T`` with the sandwich ``Sigma``.
    """
    V = state.combined_cov
    if method != "isotropic":
        A = design_matrix(state, true_source(problem, state))
        return V - A @ cov_theta @ np.swapaxes(A, 1, 2)
    A = design_matrix(state, problem.source)
    eye = np.broadcast_to(np.eye(3), V.shape)
    H_inv = solve_normal_equations(
        normal_matrix(A, eye), np.eye(7), parameter_basis(problem.model, state.q)
    )
    K = A @ H_inv @ np.swapaxes(state.weights.times(A), 1, 2)  # blocks of A H^-1 A^T V
    return V - K - np.swapaxes(K, 1, 2) + A @ cov_theta @ np.swapaxes(A, 1, 2)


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
