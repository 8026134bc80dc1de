"""Invariances of triangulation (hypothesis): exactness for any stereo pair, point order."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from geodesy.photogrammetry import homography_from_plane, triangulate, triangulate_planar
from geodesy.photogrammetry.cameras import look_at


def _stereo(seed: int):
    """Two cameras converging on a tilted plane patch: random distance, baseline, focal lengths."""
    rng = np.random.default_rng(seed)
    distance = rng.uniform(5.0, 200.0)  # world units, e.g. m
    baseline = distance * rng.uniform(0.05, 0.5)
    centre = rng.normal(scale=distance, size=3)
    normal = rng.normal(size=3)
    normal[2] = -abs(normal[2]) - 1.0  # facing the cameras (which look along +z)
    normal /= np.linalg.norm(normal)
    u = np.cross(normal, [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    a, b = rng.uniform(-0.2, 0.2, size=(2, 30)) * distance
    X = centre + a[:, None] * u + b[:, None] * v
    eye = centre + np.array([0.0, 0.0, -distance])
    side = np.array([baseline / 2, rng.uniform(-0.1, 0.1) * baseline, 0.0])
    f1, f2 = rng.uniform(300.0, 5000.0, size=2)
    cams = look_at(eye - side, centre, f1), look_at(eye + side, centre, f2)
    return X, normal, float(normal @ centre), cams, rng


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_noise_free_points_are_recovered_for_any_stereo_pair(seed: int) -> None:
    X, normal, d, (cam1, cam2), _ = _stereo(seed)
    p1, p2 = cam1.project(X), cam2.project(X)
    H = homography_from_plane(normal, d, cam1, cam2)
    scale = np.linalg.norm(cam1.centre - X.mean(axis=0))
    for tri in (triangulate(p1, p2, cam1, cam2), triangulate_planar(p1, p2, cam1, cam2, H)):
        assert np.abs(tri.points - X).max() <= 1e-9 * scale
        assert tri.rms_reprojection_px < 1e-7


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_point_order_does_not_matter(seed: int) -> None:
    X, normal, d, (cam1, cam2), rng = _stereo(seed)
    p1 = cam1.project(X) + rng.normal(size=(len(X), 2))
    p2 = cam2.project(X) + rng.normal(size=(len(X), 2))
    perm = rng.permutation(len(X))
    H = homography_from_plane(normal, d, cam1, cam2)
    for solve in (
        lambda a, b: triangulate(a, b, cam1, cam2, sigma_px=1.0),
        lambda a, b: triangulate_planar(a, b, cam1, cam2, H, sigma_px=1.0),
    ):
        a, b = solve(p1, p2), solve(p1[perm], p2[perm])
        scale = np.linalg.norm(cam1.centre - X.mean(axis=0))
        # the iteration runs until every point has converged: other points change the
        # number of sweeps, not the answer beyond the convergence tolerance
        assert np.abs(b.points - a.points[perm]).max() <= 1e-9 * scale
        sig = np.sqrt(np.diagonal(a.covariance, axis1=1, axis2=2))[perm]
        tol = 1e-6 * sig[:, :, None] * sig[:, None, :]  # in units of sigma_i sigma_j
        assert np.all(np.abs(b.covariance - a.covariance[perm]) <= tol)
