"""Closed-form similarity under the homogeneous isotropic noise model (seed 001 sec. 7).

Scale from the ratio of RMS distances to the centroids (eq. 45), rotation from
the cross-covariance (Horn's quaternion: the rotation of the Kabsch/Umeyama SVD
solution, :func:`geodesy.rotation.optimal_rotation_quaternion`), translation from
the centroids. Used as the default initial value of the iterative methods and as
the ``"isotropic"`` method that most tools report.

Seed 001: T. Honda, H. Niitsuma, K. Kanatani, "Optimal computation of 3-D similarity:
Gauss-Newton vs. Gauss-Helmert", IPSJ SIG Technical Report (CVIM), 2011.
"""

from __future__ import annotations

import numpy as np

from geodesy._typing import FloatArray
from geodesy.conditioning import ConditionedProblem
from geodesy.rotation import (
    optimal_rotation_quaternion,
    scale_rotation_minus_identity,
    scaled_quaternion_increment,
)


def isotropic_theta(problem: ConditionedProblem) -> FloatArray:
    """Isotropic closed-form estimate as ``theta = (dq, tau)`` (conditioned units)."""
    return closed_form_theta(problem.source, problem.displacement, problem.model)


def closed_form_theta(
    x: FloatArray, d: FloatArray, model: str, weights: FloatArray | None = None
) -> FloatArray:
    """The closed form of conditioned points ``x`` and displacements ``d`` (..., n, 3):
    ``theta`` (..., 7), for one problem or a stack of them.

    Everything is computed from centred coordinates and centred displacements,
    so that ``s - 1`` and the rotation keep their relative precision. For the
    ``"rigid"`` model the scale is 1 (the Kabsch rotation is then the least-squares
    rigid motion), for ``"translation"`` the motion is the mean displacement.
    ``weights`` (..., n) of 1 and 0 leave stations out (the batch's masks).
    """
    if weights is None:
        count = np.full((*x.shape[:-2], 1), float(x.shape[-2]))
        mean_d = np.einsum("...ni->...i", d) / count
    else:
        count = weights.sum(axis=-1)[..., None]
        mean_d = np.einsum("...n,...ni->...i", weights, d) / count
    if model == "translation":
        return np.concatenate([np.zeros((*mean_d.shape[:-1], 4)), mean_d], axis=-1)
    if weights is None:
        mean_x = np.einsum("...ni->...i", x) / count
        xc, dc = x - mean_x[..., None, :], d - mean_d[..., None, :]
    else:
        mean_x = np.einsum("...n,...ni->...i", weights, x) / count
        xc = (x - mean_x[..., None, :]) * weights[..., None]
        dc = (d - mean_d[..., None, :]) * weights[..., None]
    # the 3x3 moments, one product each: sum x x^T, sum d x^T, sum d d^T
    xx = xc.swapaxes(-1, -2) @ xc
    dx = dc.swapaxes(-1, -2) @ xc
    dd = dc.swapaxes(-1, -2) @ dc
    sxx = np.trace(xx, axis1=-2, axis2=-1)
    # s^2 - 1 = (2 sum x.d + sum d.d) / sum x.x   (eq. 45 without forming s^2 then - 1)
    s2_minus_1 = (2.0 * np.trace(dx, axis1=-2, axis2=-1) + np.trace(dd, axis1=-2, axis2=-1)) / sxx
    scale_change = np.zeros_like(sxx)
    if model == "similarity":
        scale_change = s2_minus_1 / (1.0 + np.sqrt(1.0 + s2_minus_1))
    H = xx + dx  # sum x'_a x_a^T; R maximises tr(R^T H) (Horn's quaternion)
    dq = scaled_quaternion_increment(scale_change, optimal_rotation_quaternion(H))
    # tau = mean(x') - S mean(x) = mean(d) - (S - I) mean(x)
    s_minus_i = scale_rotation_minus_identity(dq)
    tau = mean_d - np.einsum("...ij,...j->...i", s_minus_i, mean_x)
    return np.concatenate([dq, tau], axis=-1)
