"""Uncertainty: derivatives checked numerically, predicted covariance checked by Monte Carlo."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats
from scipy.spatial.transform import Rotation

from geodesy import EstimationOptions, estimate_similarity_batch
from geodesy.conditioning import centroid as source_centroid
from geodesy.conditioning import condition
from geodesy.packed import pack
from geodesy.rotation import RAD2MAS, rotvec_from_quaternion
from geodesy.similarity._model import design, evaluate
from geodesy.similarity._uncertainty import (
    centroid_jacobian,
    information_matrix,
    parameter_jacobian,
)
from geodesy.similarity.closed_form import isotropic_theta
from tests.networks import make_network, perturb

MC_TRIALS = 300
MC_SEED = 7


def _problem(seed: int = 3, **kwargs):
    rng = np.random.default_rng(seed)
    net = make_network(rng, n=8, **kwargs)
    src = perturb(rng, net.source_true, net.source_cov)
    tgt = perturb(rng, net.target_true, net.target_cov)
    return condition(src, tgt, pack(net.source_cov), pack(net.target_cov)), src


def _numeric_jacobian(f, x, h):
    return np.stack([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(len(x))], axis=-1)


@pytest.mark.parametrize("rotvec", [None, [0.3, -1.2, 0.5]])
def test_right_hand_side_is_minus_the_gradient_of_j(rotvec) -> None:
    """``U(r0)^T W e`` of eqs. (23)/(41) is -grad J, including the term from dW/dq."""
    problem, _ = _problem(rotvec_rad=None if rotvec is None else np.asarray(rotvec))
    theta0 = isotropic_theta(problem)
    sigma = np.sqrt(np.diag(np.linalg.inv(information_matrix(problem, evaluate(problem, theta0)))))
    # A few sigma away from the optimum, finite differences of 1e-2 sigma per parameter
    # (a 75-degree rotation about the geocentre moves the network by 5000 km: J keeps
    # only ~1e-5 absolute digits, so smaller steps drown in rounding).
    theta = theta0 + 3.0 * sigma * np.array([1, -2, 3, 1, 0.5, -0.5, 2])
    state = evaluate(problem, theta)
    rhs = design(state, state.true_source).transpose_apply(state.weighted_residuals)
    h = 1e-2 * sigma
    grad = np.array(
        [
            (evaluate(problem, theta + hi * e).cost - evaluate(problem, theta - hi * e).cost)
            / (2 * hi)
            for hi, e in zip(h, np.eye(7), strict=True)
        ]
    )
    np.testing.assert_allclose(
        rhs * sigma, -grad * sigma, rtol=0, atol=1e-5 * np.abs(rhs * sigma).max()
    )


def _reported(problem, theta):
    """(t [m], rotvec [mas], scale change [ppb]) computed from theta directly."""
    state = evaluate(problem, theta)
    t = problem.translation_to_origin(theta[4:], state.s_minus_i)
    w = RAD2MAS * rotvec_from_quaternion(state.q)
    dq = theta[:4]
    return np.concatenate([t, w, [1e9 * (2 * dq[0] + dq @ dq)]])


@pytest.mark.parametrize("rotvec", [None, [0.3, -1.2, 0.5]])
def test_parameter_jacobian_matches_finite_differences(rotvec) -> None:
    problem, src = _problem(rotvec_rad=None if rotvec is None else np.asarray(rotvec))
    theta = isotropic_theta(problem)
    state = evaluate(problem, theta)
    num = _numeric_jacobian(lambda th: _reported(problem, th), theta, 1e-7)
    np.testing.assert_allclose(parameter_jacobian(problem, state), num, rtol=1e-6, atol=1e-3)

    centroid = source_centroid(src)  # the centre of the conditioning, as the estimate uses

    def displacement(th):
        st = evaluate(problem, th)
        return problem.length * th[4:] + st.s_minus_i @ (centroid - problem.centre)

    np.testing.assert_allclose(
        centroid_jacobian(problem, state, centroid),
        _numeric_jacobian(displacement, theta, 1e-7),
        rtol=1e-6,
        atol=1e-9,
    )


@pytest.fixture(scope="module")
def monte_carlo():
    """Seeded trials on one strongly anisotropic network (depth 5x lateral, as stereo): the
    ML and the isotropic estimates of all trials, each as one estimate_similarity_batch."""
    rng = np.random.default_rng(MC_SEED)
    net = make_network(rng, n=12, spread_m=2e3, sigma_m=3e-3, anisotropy=5.0)
    draws = [
        (
            perturb(rng, net.source_true, net.source_cov),
            perturb(rng, net.target_true, net.target_cov),
        )
        for _ in range(MC_TRIALS)
    ]
    src, tgt = (np.stack(d) for d in zip(*draws, strict=True))
    covs = [np.broadcast_to(c, (MC_TRIALS, *c.shape)) for c in (net.source_cov, net.target_cov)]
    batch = estimate_similarity_batch(src, tgt, *covs)
    closed = estimate_similarity_batch(
        src, tgt, *covs, options=EstimationOptions(method="isotropic")
    )
    assert batch.ok.all() and closed.ok.all()
    runs = {"modified_gauss_helmert": batch.parameters, "isotropic": closed.parameters}
    predicted = {"modified_gauss_helmert": batch.covariance[0], "isotropic": closed.covariance[0]}
    true_rotation = _true_rotation(net)
    angle_err = {}
    for method, params in runs.items():
        rotations = Rotation.from_rotvec(params[:, 3:6] / RAD2MAS).as_matrix()
        traces = np.trace(rotations @ true_rotation.T, axis1=1, axis2=2)
        angle_err[method] = np.arccos(np.clip((traces - 1) / 2, -1, 1))
    truth = np.concatenate([net.translation, RAD2MAS * net.rotvec_rad, [1e9 * (net.scale - 1)]])
    return net, truth, runs, predicted, list(batch.cost), angle_err


def _true_rotation(net):
    return Rotation.from_rotvec(net.rotvec_rad).as_matrix()


@pytest.mark.parametrize("method", ["modified_gauss_helmert", "isotropic"])
def test_predicted_covariance_matches_monte_carlo(monte_carlo, method: str) -> None:
    _, truth, runs, predicted, _, _ = monte_carlo
    errors = runs[method] - truth
    empirical_sigma = errors.std(axis=0, ddof=1)
    predicted_sigma = np.sqrt(np.diag(predicted[method]))
    # The sample sigma of 300 trials has a relative standard error of 1/sqrt(600) = 4 %.
    np.testing.assert_allclose(empirical_sigma / predicted_sigma, 1.0, atol=0.15)
    # Mean errors consistent with zero (5 sigma of the mean of 300 trials).
    assert np.all(np.abs(errors.mean(axis=0)) < 5 * predicted_sigma / np.sqrt(MC_TRIALS))
    # Whitened errors: mean squared Mahalanobis norm ~ chi2(7), mean 7.
    m2 = np.einsum("ti,ij,tj->t", errors, np.linalg.inv(predicted[method]), errors)
    # chi2(7) has mean 7 and variance 14: 5 standard errors of the mean of the trials.
    assert abs(m2.mean() - 7.0) < 5.0 * np.sqrt(14.0 / MC_TRIALS)


def test_two_j_follows_chi_square_with_3n_minus_7_dof(monte_carlo) -> None:
    net, _, _, _, costs, _ = monte_carlo
    dof = 3 * len(net.source_true) - 7
    result = stats.kstest(2 * np.asarray(costs), stats.chi2(dof).cdf)
    assert result.pvalue > 1e-3


def test_weighted_estimate_beats_isotropic_on_rotation(monte_carlo) -> None:
    """Seed Fig. 3: with anisotropic errors the isotropic model loses most on rotation."""
    *_, angle_err = monte_carlo
    rms = {k: np.sqrt(np.mean(np.square(v))) for k, v in angle_err.items()}
    assert rms["modified_gauss_helmert"] < 0.8 * rms["isotropic"]
