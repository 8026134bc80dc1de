"""Quaternion, scale-rotation and rotation-vector helpers (seed 001 eqs. 3, 10, 11)."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from geodesy.rotation import (
    IDENTITY_QUATERNION,
    optimal_rotation_quaternion,
    quaternion_derivative_matrices,
    quaternion_increment,
    quaternion_jacobian,
    rotvec_from_quaternion,
    rotvec_jacobian,
    scale_rotation_matrix,
    scale_rotation_minus_identity,
    scaled_quaternion_increment,
)

RNG_SEED = 20261212
FD_STEP = 1e-6


def _numeric_jacobian(f, x, h=FD_STEP):
    return np.stack([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(len(x))], axis=-1)


def test_scale_rotation_matrix_is_scale_times_rotation() -> None:
    rng = np.random.default_rng(RNG_SEED)
    q = rng.normal(size=4)
    R = Rotation.from_quat(np.r_[q[1:], q[0]]).as_matrix()  # scipy is scalar-last
    np.testing.assert_allclose(scale_rotation_matrix(q), (q @ q) * R, atol=1e-14)


def test_q_matrices_are_half_the_derivative_of_s() -> None:
    """dS/dq_i = 2 Q_i (eq. 10): check the OCR'd eq. (11) by finite differences."""
    rng = np.random.default_rng(RNG_SEED + 1)
    q = rng.normal(size=4)
    dS = _numeric_jacobian(scale_rotation_matrix, q)  # (3, 3, 4)
    Q = quaternion_derivative_matrices(q)
    np.testing.assert_allclose(np.moveaxis(dS, -1, 0), 2.0 * Q, atol=1e-8)


def test_quaternion_jacobian_is_derivative_of_s_times_x() -> None:
    rng = np.random.default_rng(RNG_SEED + 2)
    q, x = rng.normal(size=4), rng.normal(size=(5, 3))
    U = quaternion_jacobian(quaternion_derivative_matrices(q), x)
    num = _numeric_jacobian(lambda p: x @ scale_rotation_matrix(p).T, q)  # (5, 3, 4)
    np.testing.assert_allclose(U, num, atol=1e-8)


def test_s_minus_identity_matches_for_large_increments() -> None:
    dq = np.array([-0.4, 0.3, -0.7, 0.2])
    np.testing.assert_allclose(
        scale_rotation_minus_identity(dq),
        scale_rotation_matrix(IDENTITY_QUATERNION + dq) - np.eye(3),
        atol=1e-15,
    )


def test_s_minus_identity_keeps_relative_precision_for_tiny_increments() -> None:
    """Compared with exact rational arithmetic on the same float increment."""
    dq = np.array([4.3e-6, -3.7e-10, 2.1e-8, -1.5e-8])
    a, v1, v2, v3 = (Fraction(float(c)) for c in dq)
    q0 = 1 + a
    exact_12 = 2 * (v1 * v2 - q0 * v3)
    exact_11 = q0 * q0 + v1 * v1 - v2 * v2 - v3 * v3 - 1
    got = scale_rotation_minus_identity(dq)
    assert got[0, 1] == pytest.approx(float(exact_12), rel=1e-15)
    assert got[0, 0] == pytest.approx(float(exact_11), rel=1e-15)


@pytest.mark.parametrize("angle", [0.0, 1e-12, 3e-6, 0.5, 3.0, np.pi])
def test_quaternion_increment_round_trip(angle: float) -> None:
    axis = np.array([0.3, -0.5, 0.81]) / np.linalg.norm([0.3, -0.5, 0.81])
    scale_change = 2.5e-6
    dq = quaternion_increment(scale_change, angle * axis)
    q = IDENTITY_QUATERNION + dq
    assert q @ q == pytest.approx(1 + scale_change, rel=1e-15)
    expected = (1 + scale_change) * Rotation.from_rotvec(angle * axis).as_matrix()
    np.testing.assert_allclose(scale_rotation_matrix(q), expected, atol=1e-15)
    np.testing.assert_allclose(rotvec_from_quaternion(q), angle * axis, atol=1e-15)


@pytest.mark.parametrize(
    "q",
    [
        [1.0, 2e-5, -1e-5, 3e-5],
        [1.0, 1e-9, 0.0, 0.0],
        [0.7, 0.3, -0.2, 0.5],
        [-0.6, 0.1, 0.2, -0.3],  # negative scalar part: same rotation as -q
        [0.01, 0.9, 0.3, -0.2],  # near 180 degrees
    ],
)
def test_rotvec_jacobian_matches_finite_differences(q: list[float]) -> None:
    q = np.asarray(q)
    np.testing.assert_allclose(
        rotvec_jacobian(q), _numeric_jacobian(rotvec_from_quaternion, q), atol=1e-7
    )


def _svd_rotation(H: np.ndarray) -> np.ndarray:
    """The Kabsch/Umeyama rotation maximising tr(R^T H): an independent computation."""
    U, _, Vt = np.linalg.svd(H)
    return U @ np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))]) @ Vt


@pytest.mark.parametrize("reflected", [False, True])
def test_horn_quaternion_is_the_svd_rotation(reflected: bool) -> None:
    """Horn's eigenvector gives the rotation of the SVD solution, also for data whose best
    orthogonal fit is a reflection (then both give the best rotation), one or a stack."""
    rng = np.random.default_rng(RNG_SEED + 7)
    H = []
    for k in range(50):
        x = rng.normal(size=(8, 3))
        R = Rotation.random(random_state=k).as_matrix()
        y = (x @ R.T) * (-1.0 if reflected else 1.0) + rng.normal(scale=0.1, size=x.shape)
        H.append((y - y.mean(0)).T @ (x - x.mean(0)))
    q = optimal_rotation_quaternion(np.array(H))
    assert q.shape == (50, 4) and np.all(q[:, 0] >= 0)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, rtol=1e-15)
    for qk, Hk in zip(q, H, strict=True):
        np.testing.assert_allclose(scale_rotation_matrix(qk), _svd_rotation(Hk), atol=1e-13)


def test_scaled_increment_keeps_the_digits_of_small_motions() -> None:
    """sqrt(s) q - 1 formed without the cancellation of q0 - 1: against the exact rational
    value for a rotation of 1e-9 rad and a scale change of 2e-9."""
    w, ds = 1e-9, 2e-9
    q = np.array([np.cos(w / 2), np.sin(w / 2), 0.0, 0.0])
    dq = scaled_quaternion_increment(ds, q)
    # sqrt(1 + ds) cos(w/2) - 1 = ds/2 - ds^2/8 - w^2/8 + O(1e-27)
    expected = ds / 2 - ds**2 / 8 - w**2 / 8
    assert abs(dq[0] - expected) <= 1e-16 * abs(expected)
    np.testing.assert_allclose(dq, quaternion_increment(ds, [w, 0.0, 0.0]), rtol=1e-15)
