"""Each station against a fit: the parts of its test (g, M, R of
:func:`~geodesy.deformation.statistics.point_tests`), the motion in the reporting axes, and
whether a set of stations determines a fit."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from geodesy._typing import BoolArray, FloatArray
from geodesy.deformation.results import StationArrays
from geodesy.deformation.statistics import PointTest
from geodesy.options import TransformModel

MIN_STATIONS = 3
"""Fewest stations a fit takes (and never collinear ones, but for a translation)."""


@dataclass(frozen=True)
class StationParts:
    """Every station against its fit (m, m^2; see :func:`point_tests` for g, M, R): the
    stations of one fit (n, ...), or of a batch's fits (B, n, ...)."""

    d: FloatArray  # (..., n, 3) residual in the fit, displacement outside
    Q: FloatArray  # (..., n, 3, 3) its covariance
    g: FloatArray  # (..., n, 3)
    M: FloatArray  # (..., n, 3, 3)
    R: FloatArray  # (..., n, 3, 3)
    tests: PointTest  # over the same leading axes


def station_arrays(
    stable: BoolArray, enough: BoolArray, enu: FloatArray, st: StationParts, alpha: float
) -> StationArrays:
    """The records' arrays of the stations of ``st`` (any leading axes, as
    :func:`in_reporting_axes` takes them; ``st.tests`` over the same axes)."""
    d_enu, q_enu, m_enu, mq_enu = in_reporting_axes(stable, enough, enu, st.d, st.Q, st.M, st.g)
    t = st.tests
    return StationArrays(
        displacement_ecef_m=st.d,
        displacement_enu_m=d_enu,
        covariance_enu_m2=q_enu,
        sigma_enu_m=_sigmas(q_enu),
        statistic=t.statistic,
        dof=t.dof,
        p_value=t.p_value,
        significant=t.p_value < alpha,
        w_enu=t.w_enu,
        redundancy_enu=t.redundancy_enu,
        mdb_enu_m=t.mdb_enu_m,
        motion_enu_m=m_enu,
        motion_covariance_enu_m2=mq_enu,
        motion_sigma_enu_m=_sigmas(mq_enu),
    )


def _sigmas(cov: FloatArray) -> FloatArray:
    """Standard deviations (..., 3) of covariances (..., 3, 3)."""
    return np.sqrt(np.clip(np.diagonal(cov, axis1=-2, axis2=-1), 0, None))


def usable(src: FloatArray, mask: BoolArray, model: TransformModel) -> BoolArray:
    """Whether the stations in ``mask`` (..., n) of ``src`` (..., n, 3), m, determine a fit:
    at least 3, and not collinear unless the model is a translation (any leading axes)."""
    count = mask.sum(axis=-1)
    if model == "translation":
        return np.asarray(count >= MIN_STATIONS)
    w = mask[..., None]
    mean = np.where(w, src, 0.0).sum(axis=-2) / np.maximum(count, 1)[..., None]
    sv = np.linalg.svd(np.where(w, src - mean[..., None, :], 0.0), compute_uv=False)
    return np.asarray((count >= MIN_STATIONS) & (sv[..., 1] > 1e-9 * sv[..., 0]))


def bias_information(
    fitted: BoolArray, W: FloatArray, Q: FloatArray, d: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``g``, ``M`` and ``R`` of :func:`point_tests` from per-station blocks (any leading
    axes): in the fit ``g = W e``, ``M = W Q W``, outside ``M = Q^+`` and ``g = M d``;
    ``R = Q W``. ``W`` (m^-2) is the inverse of the combined covariance ``V``, ``Q`` (m^2)
    the covariance of ``d`` (m), ``fitted`` (..., n) bool."""
    M = W @ Q @ W
    M[~fitted] = np.linalg.pinv(Q[~fitted], hermitian=True)
    g = np.einsum("...ij,...j->...i", np.where(fitted[..., None, None], W, M), d)
    return g, M, Q @ W


def in_reporting_axes(
    stable: BoolArray,
    enough: BoolArray,
    enu: FloatArray,
    d: FloatArray,
    Q: FloatArray,
    M: FloatArray,
    g: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The displacement, the motion and their covariances in the reporting axes (any
    leading axes: ``stable`` (..., n), ``enough`` (...) bool, ``enu`` (..., n, 3, 3)).

    Motion: relative to the similarity of the other stable stations. Outside the fit it
    is the prediction displacement ``d``; inside, the estimate of a bias at the station,
    ``M^+ g`` with covariance ``M^+`` (blocks: the deletion residual ``V Q^+ e`` and
    ``V Q^+ V``; exact for the linearised model), which the redundancy does not shrink as
    it shrinks the fitted residual. Where the others are too few to determine the
    similarity (not ``enough``), the fitted residual is all there is.
    """
    motion, motion_cov = d.copy(), Q.copy()
    inside = stable & enough[..., None]
    M_plus = np.linalg.pinv(M[inside], hermitian=True)
    motion[inside] = np.einsum("nij,nj->ni", M_plus, g[inside])
    motion_cov[inside] = M_plus
    Et = np.swapaxes(enu, -1, -2)
    return (
        np.einsum("...ij,...j->...i", enu, d),
        enu @ Q @ Et,
        np.einsum("...ij,...j->...i", enu, motion),
        enu @ motion_cov @ Et,
    )
