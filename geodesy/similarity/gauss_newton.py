"""Gauss-Newton iteration for the ML similarity (seed 001 sec. 3, eq. 23).

Seed 001: T. Honda, H. Niitsuma, K. Kanatani, "Optimal computation of 3-D similarity:
Gauss-Newton vs. Gauss-Helmert", IPSJ SIG Technical Report (CVIM), 2011.
"""

from __future__ import annotations

from typing import Any

from geodesy._typing import FloatArray
from geodesy.conditioning import ConditionedProblem
from geodesy.similarity._iterate import solve_normal_equations
from geodesy.similarity._model import (
    ModelState,
    design,
)
from geodesy.similarity._parameters import parameter_basis


def gauss_newton_step(
    problem: ConditionedProblem, state: ModelState, memory: Any
) -> tuple[FloatArray, Any]:
    """One step of eq. (23).

    Left: the Gauss-Newton Hessian ``sum A^T W A`` with ``U_a`` on the data
    ``r_a`` (eq. 22). Right: ``-grad J``; its extra term
    ``2 (e, W Q_i V S^T W e)`` of eq. (17) equals ``U(V S^T W e)^T W e``, so the
    whole right-hand side is ``U(r0)^T W e`` with the ML true positions
    ``r0 = r + V S^T W e`` (eqs. 39-41).
    """
    N = state.weights.normal(design(state, problem.source))
    b = design(state, state.true_source).transpose_apply(state.weighted_residuals)
    return solve_normal_equations(N, b, parameter_basis(problem.model, state.q)), memory
