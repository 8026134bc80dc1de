"""The similarity as a value: apply, invert, compose, matrix and parameters agree, and keep
the precision of small motions."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from geodesy import InputShapeError, estimate_similarity
from geodesy.similarity import Similarity

ECEF = np.array([[4208830.0, 2334850.0, 4171267.0], [4199000.0, 2346000.0, 4176000.0]])


@st.composite
def similarities(draw, *, small: bool = False) -> Similarity:
    """Rotations up to 170 deg (or 1e-6 rad), scale changes up to 10 % (or 1e-6), shifts up
    to 1,000 km (or 1 m)."""
    axis = np.array(draw(st.lists(st.floats(-1, 1), min_size=3, max_size=3)))
    if not np.linalg.norm(axis) > 1e-3:
        axis = np.array([0.0, 0.0, 1.0])
    angle = draw(st.floats(0.0, (1e-6 if small else np.radians(170.0))))
    rotvec_mas = np.degrees(angle * axis / np.linalg.norm(axis)) * 3.6e6
    scale_ppb = draw(st.floats(-1e8, 1e8)) * (1e-7 if small else 1.0)
    shift = np.array(draw(st.lists(st.floats(-1e6, 1e6), min_size=3, max_size=3))) * (
        1e-6 if small else 1.0
    )
    return Similarity.from_parameters([*shift, *rotvec_mas, scale_ppb])


@settings(max_examples=60, deadline=None)
@given(a=similarities(), b=similarities())
def test_compose_invert_and_matrix_agree_with_application(a: Similarity, b: Similarity) -> None:
    x = ECEF
    np.testing.assert_allclose((a @ b)(x), a(b(x)), rtol=0, atol=1e-6)
    np.testing.assert_allclose(a.inv()(a(x)), x, rtol=0, atol=1e-6)
    homogeneous = np.c_[x, np.ones(len(x))] @ a.as_matrix().T
    np.testing.assert_allclose(homogeneous[:, :3], a(x), rtol=0, atol=1e-6)
    np.testing.assert_allclose(homogeneous[:, 3], 1.0)
    R = a.rotation_matrix
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(a.as_matrix()[:3, :3], a.scale * R, rtol=1e-14, atol=1e-14)


@settings(max_examples=60, deadline=None)
@given(a=similarities())
def test_parameters_round_trip(a: Similarity) -> None:
    back = Similarity.from_parameters(a.parameters)
    np.testing.assert_allclose(back.quaternion_increment, a.quaternion_increment, atol=1e-15)
    np.testing.assert_allclose(back.translation, a.translation, rtol=1e-15, atol=1e-15)


@settings(max_examples=60, deadline=None)
@given(a=similarities(small=True))
def test_small_motions_keep_their_relative_precision(a: Similarity) -> None:
    """``a @ a.inv()`` of a motion of 1e-6 is the identity to 1e-22, not to the 1e-16 that
    forming ``S`` would leave; the inverse undoes a millimetre motion at ECEF scale."""
    identity = a @ a.inv()
    assert np.abs(identity.quaternion_increment).max() <= 1e-22
    assert np.abs(identity.translation).max() <= 1e-15 * (1.0 + np.abs(a.translation).max())
    np.testing.assert_allclose(a.inv()(a(ECEF)) - ECEF, 0.0, atol=2e-9)


def test_identity_and_bad_values() -> None:
    np.testing.assert_array_equal(Similarity.identity()(ECEF), ECEF)
    with pytest.raises(InputShapeError, match="finite"):
        Similarity([0.0, 0.0, np.nan, 0.0], [0.0, 0.0, 0.0])
    with pytest.raises(InputShapeError, match="finite"):
        Similarity([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    with pytest.raises(InputShapeError, match="zero"):
        Similarity([-1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    with pytest.raises(InputShapeError, match="7 values"):
        Similarity.from_parameters([1.0, 2.0])


def test_the_fit_returns_its_transformation(istanbul) -> None:
    a, b = istanbul
    src, tgt = a.xyz, b.xyz
    fit = estimate_similarity(src, tgt, a.cov, b.cov)
    t = fit.transformation
    np.testing.assert_array_equal(t(src), fit.transform(src))
    np.testing.assert_array_equal(t.parameters, fit.parameters)
    assert t.to_proj_pipeline() == fit.to_proj_pipeline()
    # the fit's transform fields are the value's, and agree with scipy's rotation and with
    # the homogeneous matrix
    R = fit.rotation_matrix
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-15)
    rotvec_rad = np.radians(fit.rotation_angle_deg) * fit.rotation_axis
    np.testing.assert_allclose(rotvec_rad * 180 / np.pi * 3.6e6, fit.rotation_vector_mas)
    np.testing.assert_allclose(Rotation.from_rotvec(rotvec_rad).as_matrix(), R, atol=1e-15)
    np.testing.assert_allclose(t.as_matrix()[:3, :3], fit.scale * R, rtol=0, atol=1e-15)
    assert fit.scale_change_ppb == pytest.approx((fit.scale - 1.0) * 1e9, rel=1e-6)
    np.testing.assert_array_equal(fit.quaternion, t.quaternion)
    for name in ("rotation_matrix", "rotation_vector_mas", "rotation_axis", "translation"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(fit, name)[0] = 1.0
    # the inverse carries epoch 2 back onto epoch 1 as the fit's residuals allow
    np.testing.assert_allclose(t.inv()(tgt), src, atol=0.05)


@pytest.mark.parametrize("model", ["rigid", "translation"])
def test_a_fixed_scale_is_exactly_one_in_the_fit(istanbul, model: str) -> None:
    """The increment of a unit quaternion leaves rounding in ``|q|^2``; the fit of a model
    that fixes the scale reports it as exactly 1 (0 ppb), its transformation as computed."""
    a, b = istanbul
    fit = estimate_similarity(a.xyz, b.xyz, a.cov, b.cov, model=model)
    assert fit.scale == 1.0 and fit.scale_change_ppb == 0.0 and fit.parameters[6] == 0.0
    assert abs(fit.transformation.scale_change) < 1e-15
    np.testing.assert_allclose(fit.transformation(a.xyz), fit.transform(a.xyz), rtol=0)
