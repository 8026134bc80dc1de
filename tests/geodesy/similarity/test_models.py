"""Parameter subsets (7 similarity, 6 rigid, 3 translation) and the Molodensky-Badekas form."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from geodesy import estimate_similarity
from tests.networks import make_network, perturb

METHODS = (
    "isotropic",
    "gauss_newton",
    "gauss_helmert",
    "gauss_helmert_full",
    "modified_gauss_helmert",
)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("rotvec", [[1e-6, -2e-6, 3e-6], [0.3, -0.5, 0.2]])
def test_rigid_motion_is_recovered_with_scale_one(method: str, rotvec) -> None:
    rng = np.random.default_rng(1)
    net = make_network(
        rng, n=8, scale=1.0, rotvec_rad=np.array(rotvec), translation=np.array([3.0, -2.0, 1.0])
    )
    r = estimate_similarity(
        net.source_true,
        net.target_true,
        net.source_cov,
        net.target_cov,
        method=method,
        model="rigid",
    )
    assert r.scale == 1.0 and r.scale_change_ppb == 0.0
    assert r.dof == 3 * 8 - 6
    np.testing.assert_allclose(
        r.rotation_matrix, Rotation.from_rotvec(rotvec).as_matrix(), atol=1e-11
    )
    np.testing.assert_allclose(r.transform(net.source_true), net.target_true, atol=1e-6)
    assert np.all(r.covariance[6] == 0) and np.all(r.covariance[:, 6] == 0)
    assert np.all(r.sigmas[:6] > 0)


@pytest.mark.parametrize("method", METHODS)
def test_translation_only_is_the_weighted_mean_displacement(method: str) -> None:
    """With S = I the ML translation is sum W d / sum W, W = (V + V')^-1 (independent formula)."""
    rng = np.random.default_rng(2)
    net = make_network(rng, n=9, scale=1.0, rotvec_rad=np.zeros(3))
    src = perturb(rng, net.source_true, net.source_cov)
    tgt = perturb(rng, net.target_true, net.target_cov)
    r = estimate_similarity(
        src, tgt, net.source_cov, net.target_cov, method=method, model="translation"
    )
    W = np.linalg.inv(net.source_cov + net.target_cov)
    expected = np.linalg.solve(W.sum(0), np.einsum("nij,nj->i", W, tgt - src))
    if method == "isotropic":
        expected = (tgt - src).mean(axis=0)
    np.testing.assert_allclose(r.translation, expected, rtol=0, atol=1e-9)
    assert r.dof == 3 * 9 - 3
    np.testing.assert_array_equal(r.rotation_matrix, np.eye(3))
    if method != "isotropic":
        np.testing.assert_allclose(r.covariance[:3, :3], np.linalg.inv(W.sum(0)), rtol=1e-9)
    assert np.all(r.covariance[3:] == 0)


def test_rigid_ml_with_error_free_source_and_isotropic_target_is_kabsch() -> None:
    rng = np.random.default_rng(3)
    net = make_network(rng, n=7, scale=1.0)
    tgt = net.target_true + rng.normal(scale=0.01, size=(7, 3))
    cov = np.broadcast_to(np.eye(3) * 1e-4, (7, 3, 3))
    r = estimate_similarity(
        net.source_true, tgt, np.zeros((7, 3, 3)), cov, model="rigid", method="gauss_newton"
    )
    X = net.source_true - net.source_true.mean(0)
    Y = tgt - tgt.mean(0)
    U, _, Vt = np.linalg.svd(Y.T @ X)
    R = U @ np.diag([1, 1, np.sign(np.linalg.det(U @ Vt))]) @ Vt
    np.testing.assert_allclose(r.rotation_matrix, R, atol=1e-13)


def test_nested_models_fit_worse_in_order(istanbul) -> None:
    src, tgt = istanbul
    args = (src.xyz, tgt.xyz, src.cov, tgt.cov)
    j = [estimate_similarity(*args, model=m).cost for m in ("similarity", "rigid", "translation")]
    assert j[0] <= j[1] <= j[2]


def test_molodensky_badekas_form(istanbul) -> None:
    """Rotation about the centroid: the same rotation and scale, a millimetre-level translation."""
    src, tgt = istanbul
    r = estimate_similarity(src.xyz, tgt.xyz, src.cov, tgt.cov)
    mb = r.centroid_form_parameters
    np.testing.assert_array_equal(mb[3:], r.parameters[3:])
    np.testing.assert_allclose(r.transform(r.centroid) - r.centroid, mb[:3], atol=1e-9)
    np.testing.assert_allclose(r.centroid_form_covariance[3:, 3:], r.covariance[3:, 3:], rtol=1e-12)
    sig_mb = np.sqrt(np.diag(r.centroid_form_covariance))[:3]
    assert (
        sig_mb.max() < 1e-3 < 1.0 < r.sigmas[:3].min()
    )  # < 1 mm at the centroid, > 1 m at the origin


@pytest.mark.parametrize(
    "dq",
    [
        [1e-9, 2e-5, -1e-5, 3e-6],
        [-0.2, 0.3, -0.5, 0.1],
        [-1.7, 0.2, 0.1, -0.3],
        [0.0, 0.0, 0.0, 0.0],
    ],
)
def test_rigid_renormalisation_is_exact(dq) -> None:
    from decimal import Decimal, getcontext

    from geodesy.similarity._parameters import restrict

    getcontext().prec = 50
    theta = np.concatenate([dq, [1.0, 2.0, 3.0]])
    out = restrict(theta, "rigid")
    q = np.array([1.0 + dq[0], *dq[1:]])
    np.testing.assert_allclose(out[1:4], q[1:] / np.linalg.norm(q), rtol=1e-15)
    # q0/|q| - 1 in 50-digit decimal arithmetic on the same doubles
    a, *v = (Decimal(float(c)) for c in dq)
    norm = ((1 + a) ** 2 + sum(c * c for c in v)).sqrt()
    expected = float((1 + a) / norm - 1)
    assert out[0] == pytest.approx(expected, rel=1e-14, abs=1e-300)
    assert (1 + out[0]) ** 2 + out[1:4] @ out[1:4] == pytest.approx(1.0, rel=1e-15)
