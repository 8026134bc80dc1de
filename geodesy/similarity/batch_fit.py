"""The vectorised fit of a batch: the kernels of the single estimate over a leading
problem axis, with a mask per problem, and what the deformation analysis reads of it."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from geodesy import packed
from geodesy._typing import BoolArray, FloatArray
from geodesy.budget import check_budget
from geodesy.checks import COLLINEAR_RTOL
from geodesy.covariance import block_defects, defect_text
from geodesy.options import EstimationOptions
from geodesy.rotation import (
    RAD2MAS,
    quaternion_derivative_matrices,
    rotvec_from_quaternion,
    rotvec_jacobian,
    scale_rotation_minus_identity,
)
from geodesy.similarity._design import Design
from geodesy.similarity._iterate import CONDITION_LIMIT, STEP_RTOL
from geodesy.similarity._parameters import FIXED_PARAMETERS, N_PARAMETERS, parameter_basis, restrict
from geodesy.similarity._uncertainty import PPB
from geodesy.similarity._weights import block_normal
from geodesy.similarity.batch_result import SimilarityBatch, empty_batch
from geodesy.similarity.closed_form import closed_form_theta


@dataclass(frozen=True)
class _Batch:
    """The conditioned problems (arrays over the problems still alive)."""

    x: FloatArray  # (B, n, 3) (r - c) / L
    d: FloatArray  # (B, n, 3) (r' - r) / L
    vs: FloatArray  # (6, B, n) packed covariance blocks / L^2 (geodesy.packed)
    vt: FloatArray
    w: FloatArray  # (B, n) 1 for a present station, 0 for a masked one
    centre: FloatArray  # (B, 3) m
    length: FloatArray  # (B,) m


def _basis(model: str, q: FloatArray) -> FloatArray:
    """:func:`~geodesy.similarity._parameters.parameter_basis` of ``q`` (B, 4), the
    identity made explicit: (B, 7, m)."""
    P = parameter_basis(model, q)
    return np.broadcast_to(np.eye(7), (q.shape[0], 7, 7)) if P is None else P


@dataclass
class _State:
    theta: FloatArray  # (B, 7)
    s_minus_i: FloatArray  # (B, 3, 3)
    e: FloatArray  # (B, n, 3)
    W: FloatArray  # (6, B, n) packed V^-1 blocks, zero for masked stations
    u: FloatArray  # (B, n, 3) W e
    cost: FloatArray  # (B,)
    singular: BoolArray  # (B,) a combined covariance is not positive definite

    @property
    def q(self) -> FloatArray:
        return self.theta[:, :4] + np.array([1.0, 0.0, 0.0, 0.0])

    @property
    def S(self) -> FloatArray:
        return self.s_minus_i + np.eye(3)


def _evaluate(p: _Batch, theta: FloatArray) -> _State:
    """Residuals, weights and cost of every problem (eqs. 8, 9, 12), displacement form."""
    s_minus_i = scale_rotation_minus_identity(theta[:, :4])
    e = p.d - np.einsum("bij,bnj->bni", s_minus_i, p.x) - theta[:, None, 4:]
    W, bad = packed.inverse(_combined(p, s_minus_i + np.eye(3)))
    present = p.w > 0
    W = np.where(present, W, 0.0)
    u = packed.times_vectors(W, e)
    cost = 0.5 * np.einsum("bni,bni->b", e, u)
    return _State(theta, s_minus_i, e, W, u, cost, np.asarray((bad & present).any(axis=1)))


def _combined(p: _Batch, S: FloatArray) -> FloatArray:
    """Packed ``V_a = S V[r_a] S^T + V[r'_a]`` (6, B, n) of every problem (eq. 12)."""
    return packed.congruence(S, p.vs) + p.vt


def _true_source(p: _Batch, st: _State) -> FloatArray:
    """``r0 = r + V[r] S^T W e`` (eqs. 39, 42) for every problem."""
    return p.x + packed.times_vectors(p.vs, st.u @ st.S)


def _design(st: _State, points: FloatArray) -> Design:
    """``A = [U, I]`` on ``points`` (B, n, 3) (eq. 16), implicit."""
    return Design.of(quaternion_derivative_matrices(st.q), points)


def _solve(N: FloatArray, b: FloatArray, P: FloatArray) -> tuple[FloatArray, BoolArray]:
    """``P (P^T N P)^-1 P^T b`` per problem (``b`` (B, 7) or (B, 7, k)), and the problems
    whose reduced normal matrix is singular or too ill-conditioned (CONDITION_LIMIT)."""
    M = P.swapaxes(1, 2) @ N @ P
    d = np.sqrt(np.clip(np.diagonal(M, axis1=1, axis2=2), 0.0, None))
    with np.errstate(divide="ignore", invalid="ignore"):
        eig = np.linalg.eigvalsh(M / (d[:, :, None] * d[:, None, :]))
        singular = ~(d > 0).all(axis=1) | ~(eig[:, -1] / eig[:, 0] < CONDITION_LIMIT)
        singular |= ~(eig[:, 0] > 0)
    M = np.where(singular[:, None, None], np.eye(M.shape[1]), M)
    rhs = P.swapaxes(1, 2) @ (b[..., None] if b.ndim == 2 else b)
    x = P @ np.linalg.solve(M, rhs)
    return (x[..., 0] if b.ndim == 2 else x), singular


def _step(method: str, p: _Batch, st: _State, r0: FloatArray, model: str):
    """One step of ``method`` for every problem: (delta theta, new r0, singular)."""
    if method == "modified_gauss_helmert":
        A = _design(st, _true_source(p, st))
        delta, singular = _solve(
            block_normal(st.W, A), A.transpose_apply(st.u), _basis(model, st.q)
        )
        return delta, r0, singular
    if method == "gauss_newton":
        N = block_normal(st.W, _design(st, p.x))
        rhs = _design(st, _true_source(p, st)).transpose_apply(st.u)
        delta, singular = _solve(N, rhs, _basis(model, st.q))
        return delta, r0, singular
    A = _design(st, r0)  # Gauss-Helmert, eqs. (36)-(38)
    delta, singular = _solve(block_normal(st.W, A), A.transpose_apply(st.u), _basis(model, st.q))
    lam = packed.times_vectors(st.W, A.apply(delta) - st.e)
    return delta, p.x - packed.times_vectors(p.vs, lam @ st.S), singular


@dataclass(frozen=True)
class BatchFit:
    """The fits of a batch with what the deformation analysis reads of each beyond its
    :class:`SimilarityBatch` (NaN or stand-in values where ``estimate.errors`` names a
    problem).

    Attributes
    ----------
    estimate : SimilarityBatch
    theta : (B, 7) ndarray
        The internal parameters ``(dq, tau)`` of the estimate (conditioned units).
    cost_trace : (B, k + 1) ndarray
        ``J`` at the start and after each of the ``k`` iterations run; problem ``b``'s
        trace is its first ``iterations[b] + 1`` values.
    s_minus_i : (B, 3, 3) ndarray
        ``S - I`` with ``S = s R`` (dimensionless).
    residuals_m : (B, n, 3) ndarray
        ``target - (S source + t)`` of the stations in the fit (m); zero for masked ones.
    theta_covariance : (B, 7, 7) ndarray
        Covariance of the internal parameters ``theta = (dq, tau)`` (conditioned units).
    Q : (B, 4, 3, 3) ndarray
        ``dS / dq`` at the estimate.
    true_source : (B, n, 3) ndarray
        ML true positions of the source stations, conditioned.
    centre, length : (B, 3) and (B,) ndarray
        The conditioning: ``x = (r - centre) / length`` (m).
    """

    estimate: SimilarityBatch
    theta: FloatArray
    cost_trace: FloatArray
    s_minus_i: FloatArray
    residuals_m: FloatArray
    theta_covariance: FloatArray
    Q: FloatArray
    true_source: FloatArray
    centre: FloatArray
    length: FloatArray

    def prediction_spread(self, points: FloatArray) -> FloatArray:
        """``A Sigma A^T`` (B, n, 3, 3), m^2, at error-free ``points`` (B, n, 3), m: the
        parameters' part of a predicted position's covariance
        (:meth:`SimilarityResult.transform_covariance`)."""
        x = (points - self.centre[:, None]) / self.length[:, None, None]
        return self._spread(x)

    def residual_spread(self) -> FloatArray:
        """``A Sigma A^T`` (B, n, 3, 3), m^2, at the ML true positions: what the fit takes
        off the combined covariance in the residuals' (the ML methods)."""
        return self._spread(self.true_source)

    def _spread(self, x: FloatArray) -> FloatArray:
        A = Design.of(self.Q, x).dense()
        L2 = (self.length**2)[:, None, None, None]
        return L2 * (A @ self.theta_covariance[:, None] @ A.swapaxes(-1, -2))


def fit_batch(
    src: FloatArray,
    tgt: FloatArray,
    cs: FloatArray,
    ct: FloatArray,
    present: BoolArray,
    opts: EstimationOptions,
) -> BatchFit:
    """One vectorised pass over the problems given (not modified), without the checks of
    shapes and options of :func:`estimate_similarity_batch`."""
    B = src.shape[0]
    src, tgt, cs, ct = (a.copy() for a in (src, tgt, cs, ct))
    errors: list[str | None] = [None] * B
    model = opts.model

    def fail(bad: BoolArray, why: Sequence[str] | str) -> None:
        for b in np.flatnonzero(bad).tolist():
            if errors[b] is None:
                errors[b] = why if isinstance(why, str) else why[b]

    _check_inputs(src, tgt, cs, ct, present, fail, model)
    alive = np.array([e is None for e in errors])
    # dead problems get a harmless stand-in (the first live one, or zeros) from here on
    stand_in = int(np.argmax(alive)) if alive.any() else None
    if stand_in is None:
        n, nan = src.shape[1], np.nan
        return BatchFit(
            empty_batch(B, errors, opts.uncertainty),
            theta=np.full((B, 7), nan),
            cost_trace=np.full((B, 1), nan),
            s_minus_i=np.full((B, 3, 3), nan),
            residuals_m=np.full((B, n, 3), nan),
            theta_covariance=np.full((B, 7, 7), nan),
            Q=np.full((B, 4, 3, 3), nan),
            true_source=np.full((B, n, 3), nan),
            centre=np.full((B, 3), nan),
            length=np.full(B, nan),
        )
    for arr in (src, tgt, cs, ct):
        arr[~alive] = arr[stand_in]
    present = present.copy()
    present[~alive] = present[stand_in]
    for arr, fill in ((src, 0.0), (tgt, 0.0)):
        arr[~present] = fill
    eye = np.eye(3)
    cs = np.where(present[..., None, None], cs, eye)
    ct = np.where(present[..., None, None], ct, eye)
    problem = _condition(src, tgt, cs, ct, present)
    isotropic = opts.method == "isotropic"
    theta0 = (
        closed_form_theta(problem.x, problem.d, model, problem.w)
        if opts.initial == "isotropic" or isotropic
        else np.zeros((B, 7))
    )
    state = _evaluate(problem, theta0)
    fail(state.singular & alive, _COMBINED)
    r0 = problem.x.copy()
    trace_prev = state.cost.copy()
    trace = [state.cost.copy()]  # J after each iteration (a stopped problem's repeats)
    iterations = np.zeros(B, dtype=np.int64)
    converged = np.zeros(B, dtype=bool)
    running = alive & ~state.singular
    if isotropic:  # the closed form is the estimate (no iteration)
        converged, running = running.copy(), np.zeros(B, dtype=bool)
    for k in range(1, opts.max_iter + 1):
        if not running.any():
            break
        check_budget()
        delta, r0_new, singular = _step(opts.method, problem, state, r0, model)
        fail(singular & running, _SINGULAR if k == 1 else _DIVERGED)
        running &= ~singular
        theta = np.where(running[:, None], restrict(state.theta + delta, model), state.theta)
        with np.errstate(over="ignore", invalid="ignore"):
            new = _evaluate(problem, theta)
        fail(new.singular & running, _DIVERGED)
        running &= ~new.singular
        keep = running[:, None]
        state = _State(
            np.where(keep, new.theta, state.theta),
            np.where(keep[..., None], new.s_minus_i, state.s_minus_i),
            np.where(keep[..., None], new.e, state.e),
            np.where(running[:, None], new.W, state.W),
            np.where(keep[..., None], new.u, state.u),
            np.where(running, new.cost, state.cost),
            state.singular,
        )
        r0 = np.where(keep[..., None], r0_new, r0)
        iterations[running] = k
        step = np.linalg.norm(delta, axis=1)
        done = running & (
            (np.abs(trace_prev - state.cost) <= opts.tol * trace_prev)
            | (step <= STEP_RTOL * (1.0 + np.linalg.norm(state.theta, axis=1)))
        )
        fail(running & ~np.isfinite(state.cost), _DIVERGED)
        converged |= done
        running &= ~done & np.isfinite(state.cost)
        trace_prev = np.where(running, state.cost, trace_prev)
        trace.append(state.cost.copy())
    fail(running, f"did not converge in {opts.max_iter} iterations")
    true_source = _true_source(problem, state)
    out, cov_theta = _results(
        problem, state, true_source, opts.method, model, errors, iterations, converged, present
    )
    return BatchFit(
        replace(out, uncertainty=opts.uncertainty),
        state.theta,
        np.stack(trace, axis=1),
        state.s_minus_i,
        problem.length[:, None, None] * state.e * problem.w[..., None],
        cov_theta,
        quaternion_derivative_matrices(state.q),
        true_source,
        problem.centre,
        problem.length,
    )


_COMBINED = "a combined covariance S V S^T + V' is not positive definite"


_SINGULAR = "the normal matrix is singular: collinear or coincident stations"


_DIVERGED = "the iteration diverged (singular normal matrix or combined covariance)"


def _check_inputs(src, tgt, cs, ct, present, fail, model: str) -> None:
    """Per-problem errors for bad values, too few or collinear stations."""
    B = present.shape[0]
    finite = np.isfinite(src).all(axis=2) & np.isfinite(tgt).all(axis=2)
    fail((present & ~finite).any(axis=1), "a station's coordinates hold NaN or inf")
    for name, cov in (("source", cs), ("target", ct)):
        codes = np.where(present, block_defects(cov), 0)
        bad: BoolArray = np.asarray(codes.any(axis=1))
        station = np.argmax(codes > 0, axis=1)
        fail(
            bad,
            [
                f"{name} covariance of station {station[b]} "
                f"{defect_text(cov[b, station[b]], int(codes[b, station[b]]))}"
                if bad[b]
                else ""
                for b in range(B)
            ],
        )
    count = present.sum(axis=1)
    fail(count < 3, f"need at least 3 stations for the {N_PARAMETERS[model]} parameters")
    if model != "translation":
        w = present[..., None]
        clean = np.where(w, np.nan_to_num(src, nan=0.0, posinf=0.0, neginf=0.0), 0.0)
        mean = clean.sum(axis=1) / np.maximum(count, 1)[:, None]
        centred = np.where(w, clean - mean[:, None], 0.0)
        sv = np.linalg.svd(centred, compute_uv=False)
        fail(~(sv[:, 1] > COLLINEAR_RTOL * sv[:, 0]), "the stations are collinear or coincide")


def _condition(src, tgt, cs, ct, present) -> _Batch:
    """:func:`geodesy.conditioning.condition` for every problem (masked means)."""
    w = present.astype(float)
    count = w.sum(axis=1)
    centre = np.einsum("bn,bni->bi", w, src) / count[:, None]
    spread = (src - centre[:, None]) * w[..., None]
    length = np.sqrt(np.einsum("bni,bni->b", spread, spread) / count)
    L = length[:, None, None]
    return _Batch(
        x=(src - centre[:, None]) / L,
        d=(tgt - src) / L,
        vs=packed.pack(cs) / (length**2)[:, None],
        vt=packed.pack(ct) / (length**2)[:, None],
        w=w,
        centre=centre,
        length=length,
    )


def _results(
    p, st, true_source, method, model, errors, iterations, converged, present
) -> tuple[SimilarityBatch, FloatArray]:
    """Parameters, covariance and centroid displacement of every problem: the KCR bound,
    or for ``"isotropic"`` the sandwich ``H^-1 (sum A^T V A) H^-1``, ``H = sum A^T A``
    (:func:`geodesy.similarity._uncertainty.isotropic_covariance`)."""
    B = st.theta.shape[0]
    eye7 = np.broadcast_to(np.eye(7), (B, 7, 7))
    if method == "isotropic":
        A = _design(st, p.x)
        unit = packed.pack(np.eye(3))[:, None, None] * p.w
        V = _combined(p, st.S) * p.w
        H_inv, singular = _solve(block_normal(unit, A), eye7, _basis(model, st.q))
        cov_theta = H_inv @ block_normal(V, A) @ H_inv
    else:
        A = _design(st, true_source)
        cov_theta, singular = _solve(block_normal(st.W, A), eye7, _basis(model, st.q))
    dead = np.array([e is not None for e in errors]) | singular
    for b in np.flatnonzero(singular):
        errors[b] = errors[b] or _DIVERGED
    dq, tau = st.theta[:, :4], st.theta[:, 4:]
    q = st.q
    scale_change = 2.0 * dq[:, 0] + np.sum(dq * dq, axis=1)
    if model != "similarity":
        scale_change = np.zeros(B)
    L = p.length
    translation = L[:, None] * tau - np.einsum("bij,bj->bi", st.s_minus_i, p.centre)
    params = np.concatenate(
        [translation, RAD2MAS * rotvec_from_quaternion(q), (PPB * scale_change)[:, None]], axis=1
    )
    Q = quaternion_derivative_matrices(q)
    G = np.zeros((B, 7, 7))
    G[:, 0:3, 0:4] = -2.0 * np.einsum("bijk,bk->bji", Q, p.centre)
    G[:, 0:3, 4:7] = L[:, None, None] * np.eye(3)
    G[:, 3:6, 0:4] = RAD2MAS * rotvec_jacobian(q)
    G[:, 6, 0:4] = PPB * 2.0 * q
    cov = G @ cov_theta @ G.swapaxes(1, 2)
    fixed = list(FIXED_PARAMETERS[model])
    cov[:, fixed, :] = 0.0
    cov[:, :, fixed] = 0.0
    # the centroid of the source stations, in m: (S - I)(cbar - c) + L tau, cbar - c = L mean(x)
    mean_x = np.einsum("bn,bni->bi", p.w, p.x) / p.w.sum(axis=1)[:, None]
    centroid = L[:, None] * (tau + np.einsum("bij,bj->bi", st.s_minus_i, mean_x))
    params[dead] = np.nan
    cov[dead] = np.nan
    centroid[dead] = np.nan
    cost = np.where(dead, np.nan, st.cost)
    dof = 3 * present.sum(axis=1) - N_PARAMETERS[model]
    out = SimilarityBatch(
        params, cov, centroid, cost, dof, iterations, converged & ~dead, tuple(errors)
    )
    return out, cov_theta
