"""The iteration loop shared by Gauss-Newton and the Gauss-Helmert variants."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import lapack

from geodesy._typing import FloatArray
from geodesy.budget import check_budget
from geodesy.conditioning import ConditionedProblem
from geodesy.exceptions import ConvergenceError, CovarianceError, DegenerateGeometryError
from geodesy.similarity._model import ModelState, evaluate
from geodesy.similarity._parameters import restrict
from geodesy.similarity._weights import FactorCache

StepFunction = Callable[[ConditionedProblem, ModelState, Any], tuple[FloatArray, Any]]
"""``step(problem, state, memory) -> (delta_theta, memory)``; ``memory`` carries
method-specific state between iterations (the Gauss-Helmert ``r0``)."""

STEP_RTOL = 1e-15
"""A step below ``STEP_RTOL * (1 + |theta|)`` ends the iteration too: for exactly
consistent data J keeps falling by orders of magnitude while theta is already at
rounding level, so the relative change of J never becomes small."""

CONDITION_LIMIT = 1e13
"""Largest accepted condition number of the Jacobi-scaled 7x7 normal matrix."""


def solve_normal_equations(
    N: FloatArray, b: FloatArray, basis: FloatArray | None = None
) -> FloatArray:
    """Solve the symmetric positive-definite 7x7 system ``N x = b``.

    With a ``basis`` P (7, m) of the estimated parameters, solves
    ``(P^T N P) y = P^T b`` and returns ``P y`` (``b`` may have several columns).

    Raises
    ------
    DegenerateGeometryError
        ``N`` is singular or too ill-conditioned (collinear or coincident
        stations): the parameters are not determined by the data.
    """
    if basis is not None:
        return basis @ solve_normal_equations(basis.T @ N @ basis, basis.T @ b)
    cond = normal_matrix_condition(N)
    if not cond < CONDITION_LIMIT:
        raise DegenerateGeometryError(
            f"estimate_similarity: the normal matrix is singular (condition number {cond:.3g}); "
            "the stations are collinear or coincident and do not determine the parameters."
        )
    # LAPACK directly: the 7x7 system costs microseconds, scipy.linalg's checking
    # wrappers ten times that (a monitoring backfill solves millions of them)
    factor, info = lapack.dpotrf(N)
    if info == 0:
        x, info = lapack.dpotrs(factor, b)
    if info != 0:  # positive definite to the condition limit, so only on NaN
        raise DegenerateGeometryError(
            "estimate_similarity: the normal matrix is not positive definite; the stations "
            "do not determine the parameters."
        )
    return x


def normal_matrix_condition(N: FloatArray) -> float:
    """Condition number of ``D^-1/2 N D^-1/2``, ``D = diag(N)`` (unit-free)."""
    d = np.sqrt(np.diag(N))
    if not np.all(d > 0):
        return float("inf")
    eig, _, info = lapack.dsyevd(N / d / d[:, None], compute_v=0)
    if info != 0 or not eig[0] > 0:
        return float("inf")
    return float(eig[-1] / eig[0])


@dataclass(frozen=True)
class IterationOutcome:
    """Final state and history of an iteration."""

    state: ModelState
    iterations: int
    converged: bool
    cost_trace: tuple[float, ...]
    last_step_norm: float


def iterate(
    problem: ConditionedProblem,
    theta0: FloatArray,
    step: StepFunction,
    memory: Any,
    *,
    tol: float,
    max_iter: int,
    ids: Sequence[str] | None = None,
) -> IterationOutcome:
    """Run ``step`` from ``theta0`` until J settles.

    Convergence: ``|J_{k-1} - J_k| <= tol * J_{k-1}`` (relative change of J), or a
    step below ``STEP_RTOL * (1 + |theta|)``. ``cost_trace`` holds J for the
    initial value and after every iteration.
    """
    factors = FactorCache()  # one factorisation of a full V serves the whole iteration
    state = evaluate(problem, theta0, ids=ids, factors=factors)
    trace = [state.cost]
    step_norm = float("inf")
    for k in range(1, max_iter + 1):
        check_budget()
        try:
            delta, memory = step(problem, state, memory)
        except DegenerateGeometryError as err:
            if k == 1:
                raise  # singular at the initial value: the geometry itself
            raise ConvergenceError(
                f"estimate_similarity: the iteration diverged: the normal matrix became "
                f"singular at iteration {k} ({err}). Start from initial='isotropic' or use "
                "a Gauss-Helmert method.",
                iterations=k - 1,
                last_step_norm=step_norm,
            ) from err
        theta = restrict(state.theta + delta, problem.model)
        previous = state.cost
        try:
            with np.errstate(over="ignore", invalid="ignore"):  # diagnosed just below
                state = evaluate(problem, theta, ids=ids, factors=factors)
        except CovarianceError as err:
            raise ConvergenceError(
                f"estimate_similarity: at iteration {k} ({err}) The iteration has diverged "
                "(or the covariances are degenerate for this rotation); start from "
                "initial='isotropic' or use a Gauss-Helmert method.",
                iterations=k,
                last_step_norm=float(np.linalg.norm(delta)),
            ) from err
        trace.append(state.cost)
        step_norm = float(np.linalg.norm(delta))
        if not np.isfinite(state.cost):
            raise ConvergenceError(
                f"estimate_similarity: the iteration diverged: J is {state.cost} at iteration {k}.",
                iterations=k,
                last_step_norm=step_norm,
            )
        if abs(previous - state.cost) <= tol * previous or step_norm <= STEP_RTOL * (
            1.0 + float(np.linalg.norm(theta))
        ):
            return IterationOutcome(state, k, True, tuple(trace), step_norm)
    return IterationOutcome(state, max_iter, False, tuple(trace), step_norm)
