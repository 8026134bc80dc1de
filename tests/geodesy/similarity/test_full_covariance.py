"""Full (3n, 3n) covariances and a cross covariance in the similarity fit."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize
from scipy.spatial.transform import Rotation

from geodesy import estimate_similarity
from geodesy.covariance import block_diagonal, blocks_of
from geodesy.exceptions import CovarianceError, InputShapeError, OptionError
from geodesy.rotation import scale_rotation_matrix

ITERATIVE = ("modified_gauss_helmert", "gauss_helmert", "gauss_newton")


def _network(rng: np.random.Generator, n: int, size_m: float = 1e3):
    """Stations of a local network (m), a known similarity, per-station blocks (m^2)."""
    src = rng.uniform(-size_m, size_m, (n, 3))
    R = Rotation.from_rotvec([2e-4, -1e-4, 3e-4]).as_matrix()
    tgt = (1 + 5e-5) * src @ R.T + [0.3, -0.2, 0.1]
    blocks = np.array([np.diag(rng.uniform(1, 4, 3)) * 1e-6 for _ in range(n)])
    return src, tgt, blocks


def _correlated(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Dense source, target and cross covariances (m^2) of one joint positive-definite matrix."""
    G = rng.normal(size=(6 * n, 6 * n)) / np.sqrt(6 * n)
    joint = 1e-6 * (G @ G.T + 0.2 * np.eye(6 * n))
    return joint[: 3 * n, : 3 * n], joint[3 * n :, 3 * n :], joint[: 3 * n, 3 * n :]


@pytest.mark.parametrize("method", [*ITERATIVE, "isotropic"])
def test_blocks_through_the_full_path_give_the_block_result(method: str) -> None:
    rng = np.random.default_rng(1)
    src, tgt, blocks = _network(rng, 12)
    tgt = tgt + rng.normal(scale=2e-3, size=tgt.shape)
    ref = estimate_similarity(src, tgt, blocks, blocks[::-1], method=method)
    full = estimate_similarity(
        src, tgt, block_diagonal(blocks), block_diagonal(blocks[::-1]), method=method
    )
    assert ref.covariance_model == "blocks" and full.covariance_model == "full"
    assert full.cost == pytest.approx(ref.cost, rel=1e-12)
    np.testing.assert_allclose(full.parameters, ref.parameters, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(full.covariance, ref.covariance, rtol=1e-10, atol=1e-24)
    np.testing.assert_allclose(
        full.residual_covariance, ref.residual_covariance, rtol=1e-10, atol=1e-20
    )
    np.testing.assert_allclose(full.source_adjusted, ref.source_adjusted, rtol=0, atol=1e-9)
    assert full.iterations == ref.iterations


def _brute_force(src, tgt, Vs, Vt, C, start):
    """Minimise the full-covariance J by least squares on the whitened residual, the
    Cholesky factor of V recomputed at every S (independent of the estimator's code)."""
    n = src.shape[0]

    def whitened(p: np.ndarray) -> np.ndarray:
        S = scale_rotation_matrix(np.array([1.0 + p[0], *p[1:4]]))
        St = np.kron(np.eye(n), S)
        V = St @ Vs @ St.T + Vt - St @ C - C.T @ St.T
        e = (tgt - src @ S.T - p[4:]).reshape(-1)
        return scipy.linalg.solve_triangular(np.linalg.cholesky(V), e, lower=True)

    fit = scipy.optimize.least_squares(
        whitened, start, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15, x_scale="jac"
    )
    return fit.x, 0.5 * float(fit.fun @ fit.fun)


@pytest.mark.parametrize("method", ITERATIVE)
def test_dense_correlations_match_a_brute_force_minimisation(method: str) -> None:
    rng = np.random.default_rng(8)
    n = 8
    src, tgt, _ = _network(rng, n)
    Vs, Vt, C = _correlated(rng, n)
    noise = np.linalg.cholesky(np.block([[Vs, C], [C.T, Vt]])) @ rng.normal(size=6 * n)
    src_obs, tgt_obs = src + noise[: 3 * n].reshape(n, 3), tgt + noise[3 * n :].reshape(n, 3)
    res = estimate_similarity(src_obs, tgt_obs, Vs, Vt, cross_cov=C, method=method)
    assert res.covariance_model == "full" and res.converged
    start = np.concatenate([res.quaternion_increment, res.translation]) * (1 + 1e-4)
    p, cost = _brute_force(src_obs, tgt_obs, Vs, Vt, C, start)
    assert res.cost == pytest.approx(cost, rel=1e-9)
    np.testing.assert_allclose(res.quaternion_increment, [p[0], *p[1:4]], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(res.translation, p[4:], rtol=1e-9, atol=1e-12)
    # ... and ignoring the correlations is a different (worse) answer
    blocks = estimate_similarity(src_obs, tgt_obs, Vs, Vt, cross_cov=C, covariance="blocks")
    assert blocks.covariance_model == "blocks"
    assert not np.allclose(blocks.translation, res.translation, rtol=0, atol=1e-6)


def test_cross_covariance_changes_the_fit_and_its_sign_convention() -> None:
    """C = Cov(source, target): a fully shared noise (C = Sigma = Sigma') cancels in e."""
    rng = np.random.default_rng(3)
    n = 6
    src, tgt, _ = _network(rng, n)
    common = rng.normal(scale=1e-2, size=(n, 3))  # the same error in both epochs
    _, Vt, _ = _correlated(rng, n)
    Vs = Vt.copy()
    # nearly fully shared: e = r' - S r - t carries little noise, the fit follows the data
    res = estimate_similarity(src + common, tgt + common, Vs, Vt, cross_cov=0.999 * Vs)
    indep = estimate_similarity(src + common, tgt + common, Vs, Vt)
    assert res.cost != pytest.approx(indep.cost, rel=1e-3)
    assert np.all(np.sqrt(np.diag(res.covariance)) < np.sqrt(np.diag(indep.covariance)))


def test_full_covariance_errors_name_the_station() -> None:
    rng = np.random.default_rng(4)
    n = 5
    src, tgt, blocks = _network(rng, n)
    ids = [f"P{k}" for k in range(n)]
    good = block_diagonal(blocks)
    with pytest.raises(InputShapeError, match=r"shape \(15, 15\)"):
        estimate_similarity(src, tgt, good[:12, :12], good, ids=ids)
    nan = good.copy()
    nan[7, 2] = np.nan
    with pytest.raises(InputShapeError, match=r"row 7 \(station 2 \('P2'\)\) holds NaN"):
        estimate_similarity(src, tgt, nan, good, ids=ids)
    asym = good.copy()
    asym[13, 1] = 1e-7
    with pytest.raises(CovarianceError, match=r"not symmetric in row 1 \(station 0 \('P0'\)\)"):
        estimate_similarity(src, tgt, good, asym, ids=ids)
    indefinite = good.copy()
    indefinite[9:12, 3:6] = indefinite[3:6, 9:12] = 3e-6 * np.eye(3)  # |corr| > 1
    with pytest.raises(CovarianceError, match=r"row \d+ of 3n, station 3 \('P3'\)"):
        estimate_similarity(src, tgt, indefinite, good, ids=ids)
    with pytest.raises(InputShapeError, match=r"`cross_cov`.*shape \(15, 15\)"):
        estimate_similarity(src, tgt, good, good, cross_cov=np.zeros((3, 3)), ids=ids)
    # a cross covariance that makes the joint covariance indefinite: V is not PD
    with pytest.raises(CovarianceError, match=r"combined covariance .* not positive definite"):
        estimate_similarity(src, tgt, good, good, cross_cov=2 * good, ids=ids)
    with pytest.raises(OptionError, match="gauss_helmert_full"):
        estimate_similarity(src, tgt, good, good, method="gauss_helmert_full")


def _noisy_correlated(seed: int, n: int):
    """A network, dense correlated covariances and a cross covariance, 1 mm of noise."""
    rng = np.random.default_rng(seed)
    src, tgt, _ = _network(rng, n)
    Vs, Vt, C = _correlated(rng, n)
    return rng, src, tgt + rng.normal(scale=1e-3, size=tgt.shape), Vs, Vt, C


def test_blocks_option_ignores_the_correlations() -> None:
    _, src, tgt, Vs, Vt, C = _noisy_correlated(5, 7)
    a = estimate_similarity(src, tgt, Vs, Vt, cross_cov=C, covariance="blocks")
    b = estimate_similarity(src, tgt, blocks_of(Vs), blocks_of(Vt))
    assert a.cost == b.cost
    np.testing.assert_array_equal(a.parameters, b.parameters)


def test_station_order_does_not_matter_with_full_covariances() -> None:
    n = 9
    rng, src, tgt, Vs, Vt, C = _noisy_correlated(6, n)
    perm = rng.permutation(n)
    rows = (3 * perm[:, None] + np.arange(3)).ravel()
    a = estimate_similarity(src, tgt, Vs, Vt, cross_cov=C)
    b = estimate_similarity(
        src[perm],
        tgt[perm],
        Vs[np.ix_(rows, rows)],
        Vt[np.ix_(rows, rows)],
        cross_cov=C[np.ix_(rows, rows)],
    )
    assert b.cost == pytest.approx(a.cost, rel=1e-11)
    np.testing.assert_allclose(b.parameters, a.parameters, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(b.residuals, a.residuals[perm], rtol=0, atol=1e-12)


def test_monte_carlo_of_a_correlated_network() -> None:
    """experiments/full_covariance_mc.py, 1000 seeded trials: with the full covariances the
    predicted sigmas, the 95 % coverage and the global test's false-alarm rate hold; with
    the blocks only, the centroid's sigma is 2.5-3.5 times too small and the test never
    rejects (the numbers are in the README)."""
    from experiments.full_covariance_mc import simulate

    result = simulate(1000)
    full, blocks = result["full"], result["blocks"]
    assert np.all((full.sd_ratio > 0.9) & (full.sd_ratio < 1.1)), full.sd_ratio
    assert np.all((full.coverage > 0.93) & (full.coverage < 0.97)), full.coverage
    assert 0.035 < full.false_alarms < 0.065
    assert np.all(blocks.sd_ratio[:3] > 2.0) and np.all(blocks.coverage[:3] < 0.6)
    assert blocks.false_alarms < 0.01
