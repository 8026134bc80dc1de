"""Invariances (hypothesis): exact recovery, station order, centring point.

Tolerances come from the precision of the data themselves: a coordinate of
size |r| is stored to ``EPS * |r|``, so a network of RMS radius ``spread``
determines its rotation only to about ``EPS * |r| / spread``.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from geodesy import estimate_similarity
from tests.networks import make_network, perturb

ALL_METHODS = (
    "isotropic",
    "gauss_newton",
    "gauss_helmert",
    "gauss_helmert_full",
    "modified_gauss_helmert",
)
EPS = np.finfo(float).eps
ROUNDING_FACTOR = 64  # accumulated rounding of a few dozen operations


@st.composite
def similarities(draw):
    axis = draw(
        st.tuples(*[st.floats(-1, 1) for _ in range(3)]).filter(lambda a: np.linalg.norm(a) > 0.1)
    )
    angle = draw(st.floats(0.0, np.pi))
    scale = draw(st.floats(0.5, 2.0))
    t = draw(st.tuples(*[st.floats(-1e7, 1e7) for _ in range(3)]))
    seed = draw(st.integers(0, 2**32 - 1))
    n = draw(st.integers(3, 12))
    spread = draw(st.sampled_from([50.0, 5e3, 5e5]))
    return angle * np.asarray(axis) / np.linalg.norm(axis), scale, np.asarray(t), seed, n, spread


@settings(max_examples=60, deadline=None)
@given(similarities(), st.sampled_from(ALL_METHODS))
def test_noise_free_similarity_is_recovered(params, method: str) -> None:
    """Rotations up to 180 deg, scale 0.5-2, translations up to 10,000 km."""
    rotvec, scale, t, seed, n, spread = params
    net = make_network(
        np.random.default_rng(seed),
        n=n,
        spread_m=spread,
        scale=scale,
        rotvec_rad=rotvec,
        translation=t,
    )
    r = estimate_similarity(
        net.source_true, net.target_true, net.source_cov, net.target_cov, method=method
    )
    size_m = max(np.abs(net.source_true).max(), np.abs(net.target_true).max())
    radius_m = np.sqrt(np.mean(np.sum((net.source_true - net.source_true.mean(0)) ** 2, axis=1)))
    coord_tol_m = ROUNDING_FACTOR * EPS * size_m
    angle_tol = coord_tol_m / radius_m
    np.testing.assert_allclose(
        r.rotation_matrix, Rotation.from_rotvec(rotvec).as_matrix(), rtol=0, atol=angle_tol
    )
    assert abs(r.scale - scale) <= angle_tol * scale
    np.testing.assert_allclose(
        r.transform(net.source_true), net.target_true, rtol=0, atol=coord_tol_m
    )
    np.testing.assert_allclose(r.translation, t, rtol=0, atol=angle_tol * size_m + coord_tol_m)


@settings(max_examples=30, deadline=None)
@given(
    st.floats(0.0, 1.0),
    st.floats(0.5, 2.0),
    st.integers(0, 2**32 - 1),
    st.sampled_from(("gauss_helmert", "modified_gauss_helmert")),
)
def test_identity_start_reaches_the_same_optimum(
    angle: float, scale: float, seed: int, method: str
) -> None:
    """From R = I, s = 1, t = 0 (the seed's start), rotations up to 1 rad (57 deg).

    A geodetic network far from the geocentre turns a rotation into a huge
    translation; Gauss-Newton diverges from the identity there (see README), so
    it is tested from the identity on small motions only, in test_istanbul.
    """
    rng = np.random.default_rng(seed)
    axis = rng.normal(size=3)
    net = make_network(rng, n=8, rotvec_rad=angle * axis / np.linalg.norm(axis), scale=scale)
    tgt = perturb(rng, net.target_true, net.target_cov)
    src = perturb(rng, net.source_true, net.source_cov)
    a = estimate_similarity(src, tgt, net.source_cov, net.target_cov, method=method)
    b = estimate_similarity(
        src, tgt, net.source_cov, net.target_cov, method=method, initial="identity", max_iter=200
    )
    # J's digits are bounded by the coordinates (|r'| ~ 1e7 m stored to 2e-9 m).
    assert abs(b.cost - a.cost) <= 1e-6 * max(a.cost, 1.0)
    assert np.all(np.abs(b.parameters - a.parameters) <= 1e-5 * a.sigmas)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from(ALL_METHODS))
def test_station_order_does_not_matter(seed: int, method: str) -> None:
    rng = np.random.default_rng(seed)
    net = make_network(rng, n=9)
    src = perturb(rng, net.source_true, net.source_cov)
    tgt = perturb(rng, net.target_true, net.target_cov)
    perm = rng.permutation(9)
    a = estimate_similarity(src, tgt, net.source_cov, net.target_cov, method=method)
    b = estimate_similarity(
        src[perm], tgt[perm], net.source_cov[perm], net.target_cov[perm], method=method
    )
    # Sums in another order round differently: agreement far below a sigma.
    assert np.all(np.abs(b.parameters - a.parameters) <= 1e-8 * a.sigmas)
    assert np.all(np.abs(b.covariance - a.covariance) <= 1e-8 * np.outer(a.sigmas, a.sigmas))
    np.testing.assert_allclose(b.residuals, a.residuals[perm], rtol=0, atol=1e-10)
    assert abs(b.cost - a.cost) <= 1e-9 * a.cost


@settings(max_examples=25, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.sampled_from(ALL_METHODS),
    st.sampled_from(["station", "far", "origin"]),
)
def test_result_does_not_depend_on_the_centring_point(seed: int, method: str, where: str) -> None:
    rng = np.random.default_rng(seed)
    net = make_network(rng, n=7)
    src = perturb(rng, net.source_true, net.source_cov)
    tgt = perturb(rng, net.target_true, net.target_cov)
    centre = {"station": src[3], "far": src.mean(axis=0) + 2e5, "origin": np.zeros(3)}[where]
    a = estimate_similarity(src, tgt, net.source_cov, net.target_cov, method=method)
    b = estimate_similarity(src, tgt, net.source_cov, net.target_cov, method=method, centre=centre)
    # Centring far away, or at the geocentre, brings back part of the cancellation.
    tol_sigma = 1e-6 if where == "origin" else 1e-8
    assert np.all(np.abs(b.parameters - a.parameters) <= tol_sigma * a.sigmas)
    # Covariances compared in units of sigma_i sigma_j: an element-wise relative test
    # is meaningless for a near-zero correlation.
    scale = np.outer(a.sigmas, a.sigmas)
    assert np.all(np.abs(b.covariance - a.covariance) <= tol_sigma * scale)
    assert abs(b.cost - a.cost) <= 1e-9 * a.cost
