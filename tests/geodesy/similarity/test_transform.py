"""The similarity as a value: apply, invert, compose, matrix and parameters agree, and keep
the precision of small motions."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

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
    np.testing.assert_allclose(t.parameters, fit.parameters, rtol=1e-12, atol=1e-12)
    assert t.scale == pytest.approx(fit.scale, rel=1e-15)
    np.testing.assert_allclose(t.rotation_matrix, fit.rotation_matrix, atol=1e-15)
    assert t.to_proj_pipeline() == fit.to_proj_pipeline()
    # the inverse carries epoch 2 back onto epoch 1 as the fit's residuals allow
    np.testing.assert_allclose(t.inv()(tgt), src, atol=0.05)
