"""``estimate_similarity``: the public entry point of the similarity estimators.

Seed 001: T. Honda, H. Niitsuma, K. Kanatani, "Optimal computation of 3-D similarity:
Gauss-Newton vs. Gauss-Helmert", IPSJ SIG Technical Report (CVIM), 2011.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from functools import partial
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from geodesy._typing import FloatArray
from geodesy.checks import check_geometry, validate_points
from geodesy.conditioning import ConditionedProblem, centroid, condition
from geodesy.covariance import (
    CombinedCovariance,
    EpochCovariances,
    epoch_covariances,
    propagate,
)
from geodesy.exceptions import ConvergenceError, DegenerateGeometryError
from geodesy.options import (
    Covariance,
    EstimationOptions,
    Initial,
    Method,
    TransformModel,
    Uncertainty,
    resolve,
)
from geodesy.similarity._iterate import (
    IterationOutcome,
    StepFunction,
    iterate,
    normal_matrix_condition,
)
from geodesy.similarity._model import (
    ModelState,
    evaluate,
)
from geodesy.similarity._parameters import FIXED_PARAMETERS, N_PARAMETERS
from geodesy.similarity._result import SimilarityResult
from geodesy.similarity._uncertainty import (
    axis_angle_covariance,
    centroid_jacobian,
    information_matrix,
    isotropic_covariance,
    kcr_covariance,
    parameter_jacobian,
    residual_covariance,
)
from geodesy.similarity.closed_form import isotropic_theta
from geodesy.similarity.gauss_helmert import (
    gauss_helmert_full_step,
    gauss_helmert_step,
    modified_gauss_helmert_step,
)
from geodesy.similarity.gauss_newton import gauss_newton_step
from geodesy.similarity.transform import Similarity

_STEPS: dict[str, StepFunction] = {
    "gauss_newton": gauss_newton_step,
    "gauss_helmert": gauss_helmert_step,
    "gauss_helmert_full": gauss_helmert_full_step,
    "modified_gauss_helmert": modified_gauss_helmert_step,
}
_CONTEXT = "estimate_similarity: "
_DEFAULT = EstimationOptions()


def estimate_similarity(
    source: ArrayLike,
    target: ArrayLike,
    source_cov: ArrayLike,
    target_cov: ArrayLike,
    *,
    cross_cov: ArrayLike | None = None,
    options: EstimationOptions | None = None,
    method: Method = _DEFAULT.method,
    model: TransformModel = _DEFAULT.model,
    initial: Initial = _DEFAULT.initial,
    tol: float = _DEFAULT.tol,
    max_iter: int = _DEFAULT.max_iter,
    conditioning: bool = _DEFAULT.conditioning,
    centre: ArrayLike | None = _DEFAULT.centre,
    uncertainty: Uncertainty = _DEFAULT.uncertainty,
    covariance: Covariance = _DEFAULT.covariance,
    ids: Sequence[str] | None = None,
) -> SimilarityResult:
    """Maximum-likelihood 3-D similarity between two epochs with per-station covariances.

    Minimises ``J = 1/2 sum_a e_a^T W_a e_a``, ``e_a = r'_a - S r_a - t``,
    ``W_a = (S V[r_a] S^T + V[r'_a])^-1`` over the scale-rotation ``S = s R``
    (an unnormalised quaternion, 4 unknowns) and ``t`` (3) (seed 001, eqs. 1-9).
    With full covariances the cost is ``J = 1/2 e^T V^-1 e`` with
    ``V = S~ Sigma S~^T + Sigma' - S~ C - C^T S~^T``, ``S~ = I_n (x) S``, ``C`` the
    cross covariance: the exact elimination of the true positions for correlated
    stations and epochs (:mod:`geodesy.similarity._weights`).

    Parameters
    ----------
    source : (n, 3) array_like
        ECEF coordinates of epoch 1, the "from" epoch (m).
    target : (n, 3) array_like
        ECEF coordinates of epoch 2, the "to" epoch (m), same station order.
    source_cov, target_cov : (n, 3, 3) or (3n, 3n) array_like
        Per-station covariance blocks, or the full covariance of the epoch in station
        order (x, y, z of each station in turn), m^2, taken as absolute. One epoch
        may be zero (error-free reference coordinates) as long as the combined
        covariance is positive definite.
    cross_cov : (3n, 3n) array_like, optional
        ``Cov(source noise, target noise)`` (m^2) for two epochs from one combined
        adjustment; row blocks are source stations, column blocks target stations.
    options : EstimationOptions, optional
        All the options below as one object (:mod:`geodesy.options`, which
        documents each); give either ``options`` or the keywords.
    method : str
        ``"modified_gauss_helmert"`` (sec. 6, default), ``"gauss_helmert"``
        (sec. 5, reduced 7x7 form of eq. 37), ``"gauss_helmert_full"`` (the
        (3n + 7) system of eq. 34; same iterates, a validation path),
        ``"gauss_newton"`` (sec. 3, eq. 23) or ``"isotropic"`` (closed form of
        sec. 7, eq. 45, homogeneous isotropic noise; not ML for anisotropic data).
    model : {"similarity", "rigid", "translation"}
        Parameters estimated: the 7-parameter similarity (default), a rigid
        motion (6: scale fixed at 1), or a translation only (3). Fixed
        parameters have zero variance in ``covariance``; ``dof = 3n - m``.
    initial : {"isotropic", "identity"}
        Initial value of the iterative methods: the isotropic closed form
        (default) or the identity ``R = I, s = 1, t = 0`` used in the seed's tables.
    tol : float
        Convergence when ``|J_{k-1} - J_k| <= tol * J_{k-1}`` (relative change of
        J), or when the update is at rounding level (exactly consistent data).
        The default 1e-12 needs ``conditioning=True``: without it J is noisy
        from about the 8th digit (seed Table 3) and a looser ``tol`` is needed.
    max_iter : int
        Iteration cap. Reaching it raises :class:`~geodesy.exceptions.ConvergenceError`,
        which carries the unconverged result as ``err.result``.
    conditioning : bool
        Centre, scale and use the displacement form internally (default). ``False``
        reproduces the seed's plain computation on raw coordinates.
    centre : (3,) array_like, optional
        Reference point for centring (m); default the source centroid. The
        result does not depend on it beyond rounding.
    uncertainty : {"apriori", "aposteriori"}
        Which covariance ``reported_covariance`` and ``reported_sigmas`` give
        (both are always available as ``covariance`` and ``covariance_aposteriori``).
    covariance : {"full", "blocks"}
        ``"full"`` (default) uses the full covariances and ``cross_cov`` where given;
        ``"blocks"`` keeps the 3x3 diagonal blocks only (ignores every correlation
        between stations and epochs). ``SimilarityResult.covariance_model`` says
        which was used.
    ids : sequence of str, optional
        Station ids, used in error messages.

    Returns
    -------
    SimilarityResult
        Parameters, their covariance (a-priori; ``covariance_aposteriori`` is
        scaled by the variance factor ``2J / dof``, ``dof = 3n - m``), residuals,
        adjusted positions and the convergence history.

    Raises
    ------
    InputShapeError
        Shapes differ, NaN/inf in the input, or ``ids`` of the wrong length.
    CovarianceError
        An asymmetric or indefinite block, or a singular combined covariance;
        the message names the station.
    DegenerateGeometryError
        Fewer than 3 stations, or collinear/coincident stations.
    ConvergenceError
        ``max_iter`` reached.
    OptionError
        An option outside its choices or bounds, or both ``options`` and keywords.

    See Also
    --------
    estimate_similarity_batch
        Many problems of the same size at once.
    analyze_deformation
        The stations that did not follow the similarity.
    geodesy.Similarity
        The fitted transformation as a value (``result.transformation``).

    Notes
    -----
    Position-vector convention: ``target = scale * rotation_matrix @ source +
    translation``. The covariance is the inverse of ``sum A^T W A``,
    ``A_a = [U_a, I]`` at the optimum (KCR lower bound), propagated by Jacobians
    to translation (m), rotation vector (mas), scale change (ppb), axis/angle and
    the centroid displacement.

    References
    ----------
    .. [1] T. Honda, H. Niitsuma, K. Kanatani, "Optimal computation of 3-D
       similarity: Gauss-Newton vs. Gauss-Helmert", IPSJ SIG CVIM (2011).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> src = 6.4e6 * np.array([0.6, 0.3, 0.7]) + rng.normal(scale=1e4, size=(6, 3))
    >>> tgt = src + [0.01, -0.02, 0.005]      # a pure 1-2 cm shift
    >>> cov = np.broadcast_to(np.diag([1e-6, 2e-6, 4e-6]), (6, 3, 3))
    >>> res = estimate_similarity(src, tgt, cov, cov)
    >>> np.round(res.centroid_displacement, 6)
    array([ 0.01 , -0.02 ,  0.005])
    >>> bool(res.converged), res.dof
    (True, 11)
    """
    # the keywords are this function's parameters: the options are built from them (and
    # validated) in one place, geodesy.options
    opts = resolve(options, EstimationOptions.from_mapping(locals()), "estimate_similarity")
    src, tgt = validate_points(source, target, ids, _CONTEXT)
    covs = epoch_covariances(
        source_cov,
        target_cov,
        cross_cov,
        src.shape[0],
        mode=opts.covariance,
        ids=ids,
        context=_CONTEXT,
    )
    return estimate_validated(src, tgt, covs, opts, ids)


def estimate_validated(
    src: FloatArray,
    tgt: FloatArray,
    covs: EpochCovariances,
    opts: EstimationOptions,
    ids: Sequence[str] | None = None,
    context: str = _CONTEXT,
) -> SimilarityResult:
    """:func:`estimate_similarity` of inputs already validated: finite (n, 3) coordinates
    (m) and :func:`~geodesy.covariance.epoch_covariances`. The deformation analysis fits
    subsets of validated stations this way (a sub-matrix of a valid covariance is valid:
    checking it again would cost a Cholesky factorisation per fit); its errors name
    ``context``, the function the user called."""
    method, model = opts.method, opts.model
    if src.shape[0] < 3:
        raise DegenerateGeometryError(
            f"{context}need at least 3 stations for the {N_PARAMETERS[model]} parameters of "
            f"the {model} model, got {src.shape[0]}."
        )
    if model != "translation":
        check_geometry(src, context)
    c = None if opts.centre is None else np.array(opts.centre)
    problem = condition(
        src, tgt, *covs.packed_rows(), centre=c, enabled=opts.conditioning, model=model
    )
    if covs.source_full is not None and covs.target_full is not None:
        problem = replace(
            problem,
            full=CombinedCovariance(covs, problem.length**-2, ids),
        )

    isotropic = opts.initial == "isotropic" or method == "isotropic"
    theta0 = isotropic_theta(problem) if isotropic else np.zeros(7)
    if method == "isotropic":
        state = evaluate(problem, theta0, ids=ids)
        outcome = IterationOutcome(state, 0, True, (state.cost,), 0.0)
        # the condition of the normal matrix this estimate solves: the unit-weight one
        cov_theta, information = isotropic_covariance(problem, state)
    else:
        memory: Any = problem.source if method in ("gauss_helmert", "gauss_helmert_full") else None
        outcome = iterate(
            problem, theta0, _STEPS[method], memory, tol=opts.tol, max_iter=opts.max_iter, ids=ids
        )
        information = information_matrix(problem, outcome.state)
        try:
            cov_theta = kcr_covariance(information, problem, outcome.state)
        except DegenerateGeometryError as err:
            # The geometry passed at the initial value, so this is where the iteration went.
            raise ConvergenceError(
                f"{context}{method} diverged: it ended after {outcome.iterations} iterations "
                f"at scale {outcome.state.q @ outcome.state.q:.6g} where the normal matrix is "
                "singular. Start from initial='isotropic' or use a Gauss-Helmert method.",
                iterations=outcome.iterations,
                last_step_norm=outcome.last_step_norm,
            ) from err
    result = _build_result(
        opts, problem, src, tgt, outcome, cov_theta, normal_matrix_condition(information)
    )
    if not outcome.converged:
        raise ConvergenceError(
            f"{context}{method} did not converge in {outcome.iterations} iterations "
            f"(last relative change of J {_last_relative_change(outcome):.3g}, tol {opts.tol:g}; "
            f"last step norm {outcome.last_step_norm:.3g})."
            + ("" if opts.conditioning else " Without conditioning J is noisy; loosen `tol`."),
            iterations=outcome.iterations,
            last_step_norm=outcome.last_step_norm,
            result=result,
        )
    return result


def result_at(
    src: FloatArray,
    tgt: FloatArray,
    covs: EpochCovariances,
    opts: EstimationOptions,
    theta: FloatArray,
    cov_theta: FloatArray,
    iterations: int,
    cost_trace: tuple[float, ...],
    ids: Sequence[str] | None = None,
) -> SimilarityResult:
    """The :class:`SimilarityResult` of a converged estimate computed elsewhere (one problem
    of :func:`geodesy.similarity.batch.fit_batch`, on the same validated inputs as
    :func:`estimate_validated` takes): the model at its ``theta`` (7,) and the covariance
    ``cov_theta`` (7, 7), both in the conditioned units of the default conditioning."""
    problem = condition(src, tgt, *covs.packed_rows(), model=opts.model)
    state = evaluate(problem, theta, ids=ids)
    outcome = IterationOutcome(state, iterations, True, cost_trace, 0.0)
    information = information_matrix(problem, state)
    return _build_result(
        opts, problem, src, tgt, outcome, cov_theta, normal_matrix_condition(information)
    )


def _last_relative_change(outcome: IterationOutcome) -> float:
    a, b = outcome.cost_trace[-2:]
    return abs(a - b) / a if a else float("inf")


def _build_result(
    opts: EstimationOptions,
    problem: ConditionedProblem,
    src: FloatArray,
    tgt: FloatArray,
    outcome: IterationOutcome,
    cov_theta: FloatArray,
    condition_number: float,
) -> SimilarityResult:
    state: ModelState = outcome.state
    dq, tau = state.theta[:4], state.theta[4:]
    transformation = Similarity(dq, problem.translation_to_origin(tau, state.s_minus_i))
    rotvec_mas = transformation.rotation_vector_mas
    src_centroid = centroid(src)
    G = parameter_jacobian(problem, state)
    G_centroid = G.copy()  # Molodensky-Badekas: translation of the centroid instead of the origin
    G_centroid[0:3] = centroid_jacobian(problem, state, src_centroid)
    fixed = list(FIXED_PARAMETERS[problem.model])
    cov7, cov_mb = propagate(G, cov_theta), propagate(G_centroid, cov_theta)
    for c in (cov7, cov_mb):
        c[fixed, :] = 0.0
        c[:, fixed] = 0.0
    axis_cov, angle_sigma_deg = axis_angle_covariance(rotvec_mas, cov7[3:6, 3:6])
    L = problem.length
    return SimilarityResult(
        method=opts.method,
        transformation=transformation,
        covariance=cov7,
        rotation_axis_covariance=axis_cov,
        rotation_angle_sigma_deg=angle_sigma_deg,
        centroid=src_centroid,
        centroid_displacement=L * tau + state.s_minus_i @ (src_centroid - problem.centre),
        centroid_form_covariance=cov_mb,
        cost=state.cost,
        dof=3 * problem.n - N_PARAMETERS[problem.model],
        model=problem.model,
        iterations=outcome.iterations,
        converged=outcome.converged,
        cost_trace=outcome.cost_trace,
        residuals=L * state.residuals,
        # the corrections of eq. (6)/(39) added to the data in metres, not differences
        # of conditioned positions
        source_adjusted=src + L * state.source_correction,
        target_adjusted=tgt - L * state.weights.target_gain(state.weighted_residuals),
        normal_matrix_condition=condition_number,
        conditioned=problem.exact,
        uncertainty=opts.uncertainty,
        covariance_model="blocks" if problem.full is None else "full",
        _theta_covariance=cov_theta,
        _centre=problem.centre,
        _length=L,
        _combined_covariance=partial(state.weights.scaled_blocks, L**2),
        _residual_covariance=partial(
            residual_covariance, problem, state, cov_theta, opts.method, L**2
        ),
    )
