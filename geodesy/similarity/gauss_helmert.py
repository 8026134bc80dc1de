"""Gauss-Helmert iterations for the ML similarity (seed 001 secs. 4-6).

``gauss_helmert_step`` is the reduced 7x7 form (eq. 37) with the incremental
update of the estimated true positions (eqs. 36, 38); ``gauss_helmert_full_step``
solves the full (3n + 7) system of eq. (34) and must give the same iterates;
``modified_gauss_helmert_step`` recomputes the true positions from the current
``(q, t)`` every iteration (eqs. 42-44).

Seed 001: T. Honda, H. Niitsuma, K. Kanatani, "Optimal computation of 3-D similarity:
Gauss-Newton vs. Gauss-Helmert", IPSJ SIG Technical Report (CVIM), 2011.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse
import scipy.sparse.linalg

from geodesy._typing import FloatArray
from geodesy.conditioning import ConditionedProblem
from geodesy.exceptions import DegenerateGeometryError, OptionError
from geodesy.similarity._iterate import solve_normal_equations
from geodesy.similarity._model import (
    ModelState,
    design,
)
from geodesy.similarity._parameters import parameter_basis


def _updated_true_source(
    problem: ConditionedProblem, state: ModelState, lam: FloatArray
) -> FloatArray:
    """``r0 <- r - (Sigma S~^T - C) lambda`` (eq. 35/38; blocks: ``r - V[r] S^T lambda``),
    S of the linearisation point."""
    return problem.source - state.weights.source_gain(lam)


def gauss_helmert_step(
    problem: ConditionedProblem, state: ModelState, r0: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """One reduced Gauss-Helmert step (eq. 37); ``r0`` starts at the data (step 1)."""
    A = design(state, r0)
    delta = solve_normal_equations(
        state.weights.normal(A),
        A.transpose_apply(state.weighted_residuals),
        parameter_basis(problem.model, state.q),
    )
    # eq. (36): lambda = V^-1 (U0 dq + dt - e)
    lam = state.weights.solve(A.apply(delta) - state.residuals)
    return delta, _updated_true_source(problem, state, lam)


def gauss_helmert_full_step(
    problem: ConditionedProblem, state: ModelState, r0: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """One Gauss-Helmert step from the full (3n + 7) system of eq. (34), solved sparse.

    ``[[-V, A], [A^T, 0]] [lambda; dtheta] = [e; 0]`` with ``V`` block diagonal,
    equilibrated by a symmetric diagonal scaling before the factorisation.
    A validation path for the reduced form: same iterates, more work; per-station
    blocks only (with full covariances the system is dense: use the reduced form).
    """
    if state.weights.full:
        raise OptionError(
            "estimate_similarity: method='gauss_helmert_full' takes per-station covariance "
            "blocks only; with full covariances use 'gauss_helmert' (the same iterates)."
        )
    n = problem.n
    P = parameter_basis(problem.model, state.q)
    A_design = design(state, r0)
    A_full = A_design.dense().reshape(3 * n, 7)
    A = A_full if P is None else A_full @ P
    # Symmetric diagonal scaling D K D: V is of the size of the covariances (tiny),
    # A of the coordinates; unscaled, the KKT matrix loses ~8 digits to rounding.
    d_lam = 1.0 / np.sqrt(np.diagonal(state.combined_cov, axis1=1, axis2=2).ravel())
    A_scaled = d_lam[:, None] * A
    d_theta = 1.0 / np.linalg.norm(A_scaled, axis=0)
    A_scaled *= d_theta
    rows = np.repeat(np.arange(3 * n).reshape(n, 3), 3, axis=1).ravel()
    cols = np.tile(np.arange(3 * n).reshape(n, 3), (1, 3)).ravel()
    V_scaled = -state.combined_cov.ravel() * d_lam[rows] * d_lam[cols]
    V = scipy.sparse.csc_matrix((V_scaled, (rows, cols)), shape=(3 * n, 3 * n))
    A_sp = scipy.sparse.csc_matrix(A_scaled)
    K = scipy.sparse.bmat([[V, A_sp], [A_sp.T, None]], format="csc")
    rhs = np.concatenate([d_lam * state.residuals.ravel(), np.zeros(A.shape[1])])
    try:
        # Natural order without pivoting eliminates the (regular) -V blocks first, so the
        # factor keeps the arrow structure: O(n) fill instead of SuperLU's default O(n^2).
        lu = scipy.sparse.linalg.splu(
            K, permc_spec="NATURAL", diag_pivot_thresh=0.0, options={"SymmetricMode": True}
        )
        sol = np.concatenate([d_lam, d_theta]) * lu.solve(rhs)
        if P is not None:
            sol = np.concatenate([sol[: 3 * n], P @ sol[3 * n :]])
    except RuntimeError:  # "Factor is exactly singular"
        sol = np.full(3 * n + 7, np.nan)
    if not np.all(np.isfinite(sol)):
        # Same diagnosis as the reduced form, whose normal matrix is the Schur complement.
        solve_normal_equations(state.weights.normal(A_design), np.zeros(7), P)
        raise DegenerateGeometryError(
            "estimate_similarity: the sparse factorisation of the (3n + 7) system of eq. (34) "
            "failed although its Schur complement is regular; use method='gauss_helmert'."
        )
    lam = sol[: 3 * n].reshape(n, 3)
    return sol[3 * n :], _updated_true_source(problem, state, lam)


def modified_gauss_helmert_step(
    problem: ConditionedProblem, state: ModelState, memory: None
) -> tuple[FloatArray, None]:
    """One modified Gauss-Helmert step (eqs. 42-44): ``r0`` from the current (q, t)."""
    A = design(state, state.true_source)
    delta = solve_normal_equations(
        state.weights.normal(A),
        A.transpose_apply(state.weighted_residuals),
        parameter_basis(problem.model, state.q),
    )
    return delta, memory
