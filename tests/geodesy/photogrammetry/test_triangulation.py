"""Two-view triangulation (seed 000): exactness, constraints, plane, decomposition, covariance, statistics."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from geodesy import DegenerateGeometryError, InputShapeError
from geodesy.photogrammetry import (
    Camera,
    decompose_homography,
    homography_from_plane,
    triangulate,
    triangulate_planar,
)
from geodesy.photogrammetry.cameras import F0, fundamental_matrix
from geodesy.photogrammetry.homography import choose_by_depth
from geodesy.photogrammetry.triangulation import epipolar_xi, homography_xi
from tests.geodesy.photogrammetry.scenes import DISTANCE, NORMAL, scene

SEED = 3


def _numeric_T(fn, p, h=1e-4):
    return np.stack([(fn(p + h * e)[0] - fn(p - h * e)[0]) / (2 * h) for e in np.eye(4)], axis=-1)


def test_constraint_jacobians_match_finite_differences() -> None:
    p = np.random.default_rng(SEED).normal(scale=200, size=(6, 4))
    np.testing.assert_allclose(epipolar_xi(p)[1], _numeric_T(epipolar_xi, p), atol=1e-6)
    np.testing.assert_allclose(homography_xi(p)[1], _numeric_T(homography_xi, p), atol=1e-6)


def test_noise_free_points_are_triangulated_exactly() -> None:
    cam1, cam2, X = scene()
    p1, p2 = cam1.project(X), cam2.project(X)
    for tri in (
        triangulate(p1, p2, cam1, cam2),
        triangulate_planar(p1, p2, cam1, cam2, homography_from_plane(NORMAL, DISTANCE, cam1, cam2)),
    ):
        np.testing.assert_allclose(tri.points, X, rtol=0, atol=1e-12)
        assert tri.rms_reprojection_px < 1e-9


def test_corrected_points_satisfy_the_constraints() -> None:
    cam1, cam2, X = scene()
    rng = np.random.default_rng(SEED)
    p1 = cam1.project(X) + rng.normal(scale=2.0, size=(len(X), 2))
    p2 = cam2.project(X) + rng.normal(scale=2.0, size=(len(X), 2))
    gen = triangulate(p1, p2, cam1, cam2)
    F = fundamental_matrix(cam1, cam2)
    h1 = np.column_stack([gen.corrected_px[:, :2] / F0, np.ones(len(X))])
    h2 = np.column_stack([gen.corrected_px[:, 2:] / F0, np.ones(len(X))])
    residual = np.einsum("ni,ij,nj->n", h1, F / np.linalg.norm(F), h2)
    assert np.abs(residual).max() < 1e-14
    H = homography_from_plane(NORMAL, DISTANCE, cam1, cam2)
    pla = triangulate_planar(p1, p2, cam1, cam2, H)
    xi, _ = homography_xi(pla.corrected_px)
    assert np.abs(xi @ (H.ravel() / np.linalg.norm(H))).max() < 1e-9 * F0**2  # px^2 scale
    assert np.abs(pla.points @ NORMAL - DISTANCE).max() < 1e-12  # on the plane
    assert np.abs(gen.points @ NORMAL - DISTANCE).max() > 1e-3  # general triangulation is not


def test_first_approximation_and_exact_are_close_and_planar_beats_general() -> None:
    cam1, cam2, X = scene()
    rng = np.random.default_rng(SEED + 1)
    H = homography_from_plane(NORMAL, DISTANCE, cam1, cam2)
    p1 = cam1.project(X) + rng.normal(scale=2.0, size=(len(X), 2))
    p2 = cam2.project(X) + rng.normal(scale=2.0, size=(len(X), 2))
    exact = triangulate_planar(p1, p2, cam1, cam2, H)
    first = triangulate_planar(p1, p2, cam1, cam2, H, first_approximation=True)
    general = triangulate(p1, p2, cam1, cam2)

    def rms(t):
        return np.sqrt(np.mean(np.sum((t.points - X) ** 2, axis=1)))

    assert (
        abs(first.rms_reprojection_px - exact.rms_reprojection_px)
        < 1e-3 * exact.rms_reprojection_px
    )
    assert rms(exact) < 0.5 * rms(general)


def test_reprojection_statistics_over_trials() -> None:
    """N e^2 / sigma^2 is about N (general) and 2N (planar, known H) (seed 000 sec. 7)."""
    cam1, cam2, X = scene()
    H = homography_from_plane(NORMAL, DISTANCE, cam1, cam2)
    rng = np.random.default_rng(SEED + 2)
    sigma, n, gen, pla = 2.0, len(X), [], []
    for _ in range(40):
        p1 = cam1.project(X) + rng.normal(scale=sigma, size=(n, 2))
        p2 = cam2.project(X) + rng.normal(scale=sigma, size=(n, 2))
        gen.append(n * triangulate(p1, p2, cam1, cam2).rms_reprojection_px ** 2 / sigma**2)
        pla.append(
            n * triangulate_planar(p1, p2, cam1, cam2, H).rms_reprojection_px ** 2 / sigma**2
        )
    # chi2 with N and 2N dof: mean over 40 trials within 4 standard errors
    assert abs(np.mean(gen) - n) < 4 * np.sqrt(2 * n / 40)
    assert abs(np.mean(pla) - 2 * n) < 4 * np.sqrt(4 * n / 40)


def test_predicted_covariance_matches_monte_carlo() -> None:
    cam1, cam2, X = scene()
    X = X[::20]  # a few points
    rng = np.random.default_rng(SEED + 3)
    sigma = 1.0
    p1, p2 = cam1.project(X), cam2.project(X)
    predicted = triangulate(p1, p2, cam1, cam2, sigma_px=sigma).covariance
    draws = np.array(
        [
            triangulate(
                p1 + rng.normal(scale=sigma, size=p1.shape),
                p2 + rng.normal(scale=sigma, size=p2.shape),
                cam1,
                cam2,
            ).points
            for _ in range(400)
        ]
    )
    empirical = np.einsum("tni,tnj->nij", draws - X, draws - X) / len(draws)
    ratio = np.sqrt(
        np.diagonal(empirical, axis1=1, axis2=2) / np.diagonal(predicted, axis1=1, axis2=2)
    )
    np.testing.assert_allclose(ratio, 1.0, atol=0.15)  # 400 draws: sigma known to ~3.5 %
    ev = np.linalg.eigvalsh(predicted)
    assert np.all(np.sqrt(ev[:, -1] / ev[:, 0]) > 3)  # depth uncertainty several times the lateral


def test_whitened_errors_follow_the_predicted_covariance() -> None:
    """Full covariance, correlations included: E[e^T V^+ e] = rank V (3 general, 2 planar)."""
    cam1, cam2, X = scene()
    X = X[::20]
    rng = np.random.default_rng(SEED + 11)
    sigma = 1.0
    p1, p2 = cam1.project(X), cam2.project(X)
    H = homography_from_plane(NORMAL, DISTANCE, cam1, cam2)
    cases = (
        (lambda a, b, **kw: triangulate(a, b, cam1, cam2, **kw), 3),
        (lambda a, b, **kw: triangulate_planar(a, b, cam1, cam2, H, **kw), 2),
    )
    for solve, rank in cases:
        V = solve(p1, p2, sigma_px=sigma).covariance
        assert np.all(np.linalg.matrix_rank(V, tol=1e-9 * np.abs(V).max()) == rank)
        W = np.linalg.pinv(V, hermitian=True, rcond=1e-9)
        draws = np.array(
            [
                solve(
                    p1 + rng.normal(scale=sigma, size=p1.shape),
                    p2 + rng.normal(scale=sigma, size=p2.shape),
                ).points
                - X
                for _ in range(400)
            ]
        )
        stat = np.einsum("tni,nij,tnj->tn", draws, W, draws)  # chi^2(rank) per draw and point
        # 2800 values: the mean of chi^2(rank) is known to sqrt(2 rank / 2800) (0.046, 0.038)
        assert abs(stat.mean() - rank) < 4 * np.sqrt(2 * rank / stat.size)


def test_decomposition_recovers_plane_and_motion() -> None:
    R2 = Rotation.from_rotvec([0.05, -0.2, 0.02]).as_matrix()
    t2 = np.array([1.0, 0.2, 0.1])
    cam1, cam2 = Camera(np.eye(3), np.zeros(3), 600.0), Camera(R2, t2, 700.0)
    n = np.array([0.1, -0.2, 1.0]) / np.linalg.norm([0.1, -0.2, 1.0])
    d = 5.0
    H = homography_from_plane(n, d, cam1, cam2)
    sols = decompose_homography(7.3 * H, 600.0, 700.0)  # any scale of H
    baseline = np.linalg.norm(t2)
    match = [
        s
        for s in sols
        if np.allclose(s.normal, n, atol=1e-9)
        and np.allclose(s.translation, t2 / baseline, atol=1e-9)
    ]
    assert len(match) == 1
    assert match[0].distance == pytest.approx(d / baseline, rel=1e-9)
    np.testing.assert_allclose(match[0].rotation, R2, atol=1e-9)
    X = np.column_stack([np.random.default_rng(1).uniform(-2, 2, (20, 2)), np.zeros(20)])
    X[:, 2] = (d - X[:, :2] @ n[:2]) / n[2]
    chosen = choose_by_depth(sols, cam1.project(X), 600.0)
    assert chosen in match or np.allclose(chosen.normal, n, atol=1e-9)


def test_errors() -> None:
    cam1, cam2, X = scene()
    with pytest.raises(InputShapeError, match="two \\(n, 2\\) arrays"):
        triangulate(np.zeros((3, 3)), np.zeros((3, 3)), cam1, cam2)
    behind = X + np.array([0.0, 0.0, -20.0])  # behind both cameras (z < -10)
    with pytest.raises(DegenerateGeometryError, match="behind a camera"):
        triangulate(cam1.project(behind), cam2.project(behind), cam1, cam2)
    with pytest.raises(DegenerateGeometryError, match="no baseline"):
        triangulate(cam1.project(X), cam1.project(X), cam1, cam1)
    with pytest.raises(ValueError, match="rotation matrix"):
        Camera(np.ones((3, 3)), np.zeros(3), 600.0)


def test_homography_estimation() -> None:
    """Exact on noise-free data; N e^2/sigma^2 near 2N - 8; FNS and exact nearly equal; known plane better."""
    from geodesy.photogrammetry.homography import estimate_homography

    cam1, cam2, X = scene()
    H = homography_from_plane(NORMAL, DISTANCE, cam1, cam2)
    Hn = H / np.linalg.norm(H) * np.sign(H[2, 2])
    p1, p2 = cam1.project(X), cam2.project(X)
    for method in ("least_squares", "fns", "exact"):
        np.testing.assert_allclose(
            estimate_homography(p1, p2, method=method).matrix, Hn, atol=1e-12
        )
    rng = np.random.default_rng(SEED + 4)
    n, sigma = len(X), 2.0
    chi, gap, known, unknown = [], [], [], []
    for _ in range(20):
        q1 = p1 + rng.normal(scale=sigma, size=p1.shape)
        q2 = p2 + rng.normal(scale=sigma, size=p2.shape)
        exact = estimate_homography(q1, q2)
        fns = estimate_homography(q1, q2, method="fns")
        chi.append(exact.reprojection_sq_px2 / sigma**2)
        gap.append(
            abs(fns.reprojection_sq_px2 - exact.reprojection_sq_px2) / exact.reprojection_sq_px2
        )
        known.append(
            np.sqrt(np.mean(np.sum((triangulate_planar(q1, q2, cam1, cam2, H).points - X) ** 2, 1)))
        )
        unknown.append(
            np.sqrt(
                np.mean(
                    np.sum(
                        (triangulate_planar(q1, q2, cam1, cam2, exact.matrix).points - X) ** 2, 1
                    )
                )
            )
        )
    dof = 2 * n - 8
    assert abs(np.mean(chi) - dof) < 4 * np.sqrt(2 * dof / 20)
    assert np.mean(gap) < 1e-3
    assert np.mean(known) < np.mean(unknown)


def test_planar_epochs_feed_the_similarity_only_with_a_plane_sigma() -> None:
    """Rank-2 planar covariances share the moved plane's normal as null direction."""
    from geodesy import CovarianceError, estimate_similarity
    from geodesy.photogrammetry import triangulate_points

    cam1, cam2, X = scene()
    rng = np.random.default_rng(SEED + 7)
    rot, t, s = Rotation.from_rotvec(np.radians(4.0) * np.array([0.0, 1.0, 0.0])), [0.1, 0, 0], 1.01
    n2 = rot.apply(NORMAL)
    Y = s * rot.apply(X) + t
    images = [
        (
            cam1.project(P) + rng.normal(scale=0.5, size=(len(P), 2)),
            cam2.project(P) + rng.normal(scale=0.5, size=(len(P), 2)),
        )
        for P in (X, Y)
    ]
    planes = [(NORMAL, DISTANCE), (n2, s * DISTANCE + n2 @ t)]

    def epochs(plane_sigma):
        return [
            triangulate_points(
                q1, q2, cam1, cam2, plane=pl, sigma_px=0.5, plane_sigma=plane_sigma
            ).triangulation
            for (q1, q2), pl in zip(images, planes, strict=True)
        ]

    a, b = epochs(None)
    with pytest.raises(CovarianceError, match="station 0"):
        estimate_similarity(a.points, b.points, a.covariance, b.covariance)
    a, b = epochs(1e-3)
    assert np.allclose(np.linalg.eigvalsh(a.covariance)[:, 0], 1e-6, rtol=1e-6)  # n n^T added
    fit = estimate_similarity(a.points, b.points, a.covariance, b.covariance)
    assert abs(fit.scale - s) < 5e-3
    assert np.degrees((Rotation.from_matrix(fit.rotation_matrix) * rot.inv()).magnitude()) < 0.5
    assert np.linalg.norm(fit.translation - t) < 0.02
    with pytest.raises(ValueError, match="plane_sigma needs a plane"):
        triangulate_points(*images[0], cam1, cam2, plane_sigma=1e-3)
