"""Bad input raises typed errors whose messages name the station and the problem."""

from __future__ import annotations

import numpy as np
import pytest

from geodesy import (
    ConvergenceError,
    CovarianceError,
    DegenerateGeometryError,
    InputShapeError,
    estimate_similarity,
)
from tests.networks import make_network, perturb

IDS = tuple(f"S{i:02d}" for i in range(6))


@pytest.fixture
def data():
    rng = np.random.default_rng(5)
    net = make_network(rng, n=6)
    src = perturb(rng, net.source_true, net.source_cov)
    tgt = perturb(rng, net.target_true, net.target_cov)
    return src, tgt, net.source_cov.copy(), net.target_cov.copy()


def test_shape_mismatch(data) -> None:
    src, tgt, cs, ct = data
    with pytest.raises(InputShapeError, match=r"Expected `target` to have shape \(6, 3\)"):
        estimate_similarity(src, tgt[:5], cs, ct)
    with pytest.raises(InputShapeError, match=r"Expected `source_cov` to have shape \(6, 3, 3\)"):
        estimate_similarity(src, tgt, cs[:, :2], ct)
    with pytest.raises(InputShapeError, match=r"shape \(n, 3\)"):
        estimate_similarity(src[:, :2], tgt[:, :2], cs, ct)


def test_nan_names_the_station(data) -> None:
    src, tgt, cs, ct = data
    tgt = tgt.copy()
    tgt[4, 1] = np.nan
    with pytest.raises(InputShapeError, match=r"`target` of station 4 \('S04'\) holds NaN"):
        estimate_similarity(src, tgt, cs, ct, ids=IDS)
    cs[2, 0, 0] = np.inf
    with pytest.raises(InputShapeError, match=r"`source_cov` of station 2 holds NaN"):
        estimate_similarity(src, data[1], cs, ct)


def test_asymmetric_covariance(data) -> None:
    src, tgt, cs, ct = data
    ct[3, 0, 1] += 1e-6
    with pytest.raises(
        CovarianceError, match=r"`target_cov` of station 3 \('S03'\) is not symmetric"
    ):
        estimate_similarity(src, tgt, cs, ct, ids=IDS)


def test_indefinite_covariance(data) -> None:
    src, tgt, cs, ct = data
    cs[1] = np.diag([1e-4, 1e-4, -1e-6])
    with pytest.raises(CovarianceError, match=r"station 1 .* not positive semi-definite"):
        estimate_similarity(src, tgt, cs, ct, ids=IDS)


def test_zero_covariance_in_both_epochs_is_singular(data) -> None:
    src, tgt, cs, ct = data
    cs[5] = 0.0
    ct[5] = 0.0
    with pytest.raises(CovarianceError, match=r"combined covariance .* station 5 \('S05'\)"):
        estimate_similarity(src, tgt, cs, ct, ids=IDS)


def test_error_free_reference_epoch_is_allowed(data) -> None:
    src, tgt, cs, ct = data
    r = estimate_similarity(src, tgt, np.zeros_like(cs), ct)
    assert r.converged
    np.testing.assert_allclose(r.source_adjusted, src, atol=0)  # nothing to adjust


def test_zero_source_cov_and_equal_isotropic_target_cov_is_least_squares(data) -> None:
    """Then ML is ordinary least squares: Umeyama's solution, computed here independently."""
    src, tgt, _, _ = data
    n = len(src)
    cov = np.broadcast_to(np.eye(3) * 1e-4, (n, 3, 3))
    r = estimate_similarity(src, tgt, np.zeros((n, 3, 3)), cov)
    mx, my = src.mean(0), tgt.mean(0)
    X, Y = src - mx, tgt - my
    U, D, Vt = np.linalg.svd(Y.T @ X / n)
    E = np.diag([1, 1, np.sign(np.linalg.det(U @ Vt))])
    R = U @ E @ Vt
    s = np.trace(np.diag(D) @ E) / (np.sum(X * X) / n)
    np.testing.assert_allclose(r.rotation_matrix, R, atol=1e-13)
    assert r.scale == pytest.approx(s, rel=1e-13)
    np.testing.assert_allclose(r.transform(mx), my - (Y - s * X @ R.T).mean(0), atol=1e-6)


def test_too_few_stations(data) -> None:
    src, tgt, cs, ct = data
    with pytest.raises(DegenerateGeometryError, match="at least 3 stations"):
        estimate_similarity(src[:2], tgt[:2], cs[:2], ct[:2])


def test_collinear_stations(data) -> None:
    src, _tgt, cs, ct = data
    line = src[0] + np.outer(np.arange(6.0), [100.0, 50.0, -20.0])
    with pytest.raises(DegenerateGeometryError, match="collinear"):
        estimate_similarity(line, line + 0.01, cs, ct)


@pytest.mark.parametrize(("offset_m", "collinear"), [(3e-4, False), (1e-8, True)])
def test_nearly_collinear_stations_are_decided_on_the_singular_values(
    data, offset_m: float, collinear: bool
) -> None:
    """Off a 500 m line by 0.3 mm (singular-value ratio 7e-7) the rotation about the line is
    still determined; by 10 nm (~1e-11, below COLLINEAR_RTOL) it is not. Both are below the
    ratio the 3x3 scatter matrix can resolve, so the SVD decides."""
    src, _tgt, cs, ct = data
    line = src[0] + np.outer(np.arange(6.0), [100.0, 50.0, -20.0])
    line[::2] += offset_m * np.array([1.0, -2.0, 0.0]) / np.sqrt(5.0)  # off the line
    sv = np.linalg.svd(line - line.mean(axis=0), compute_uv=False)
    assert sv[1] / sv[0] < 1e-6  # beyond the scatter matrix's resolution
    if collinear:
        with pytest.raises(DegenerateGeometryError, match="collinear"):
            estimate_similarity(line, line + 0.01, cs, ct, model="rigid")
    else:
        assert estimate_similarity(line, line + 0.01, cs, ct, model="rigid").converged


def test_coincident_stations(data) -> None:
    src, _tgt, cs, ct = data
    same = np.broadcast_to(src[0], src.shape)
    with pytest.raises(DegenerateGeometryError, match="coincide"):
        estimate_similarity(same, same, cs, ct)


def test_ids_of_wrong_length(data) -> None:
    with pytest.raises(InputShapeError, match="5 ids for 6 stations"):
        estimate_similarity(*data, ids=IDS[:5])


def test_unknown_method_and_initial(data) -> None:
    with pytest.raises(ValueError, match=r"`method` must be one of .*, got 'lm'"):
        estimate_similarity(*data, method="lm")
    with pytest.raises(ValueError, match="`initial` must be one of"):
        estimate_similarity(*data, initial="zero")


def test_iteration_cap_raises_with_the_partial_result(data) -> None:
    with pytest.raises(ConvergenceError, match="did not converge in 1 iterations") as info:
        estimate_similarity(*data, initial="identity", tol=0.0, max_iter=1)
    err = info.value
    assert err.iterations == 1
    assert err.result is not None and not err.result.converged
    assert len(err.result.cost_trace) == 2


def test_divergence_is_a_convergence_error(data) -> None:
    """Gauss-Newton from the identity on a 30-degree rotation about the geocentre."""
    rng = np.random.default_rng(1)
    net = make_network(rng, n=8, rotvec_rad=np.array([0.0, 0.0, 0.5]), scale=1.0)
    with pytest.raises(ConvergenceError, match=r"diverged|did not converge"):
        estimate_similarity(
            net.source_true,
            net.target_true,
            net.source_cov,
            net.target_cov,
            method="gauss_newton",
            initial="identity",
        )
