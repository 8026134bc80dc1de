"""Closed-form similarity under the homogeneous isotropic noise model (seed 001 sec. 7).

Scale from the ratio of RMS distances to the centroids (eq. 45), rotation from
the SVD of the cross-covariance (the Kabsch/Umeyama solution), translation from
the centroids. Used as the default initial value of the iterative methods and as
the ``"isotropic"`` method that most tools report.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from geodesy._typing import FloatArray
from geodesy.conditioning import ConditionedProblem
from geodesy.rotation import quaternion_increment, scale_rotation_minus_identity


def isotropic_theta(problem: ConditionedProblem) -> FloatArray:
    """Isotropic closed-form estimate as ``theta = (dq, tau)`` (conditioned units).

    Everything is computed from centred coordinates and centred displacements,
    so that ``s - 1`` and the rotation keep their relative precision. For the
    ``"rigid"`` model the scale is 1 (the Kabsch rotation is then the least-squares
    rigid motion), for ``"translation"`` the motion is the mean displacement.
    """
    if problem.model == "translation":
        return np.concatenate([np.zeros(4), problem.displacement.mean(axis=0)])
    x = problem.source - problem.source.mean(axis=0)
    d = problem.displacement - problem.displacement.mean(axis=0)
    sxx = float(np.sum(x * x))
    # s^2 - 1 = (2 sum x.d + sum d.d) / sum x.x   (eq. 45 without forming s^2 then - 1)
    s2_minus_1 = (2.0 * float(np.sum(x * d)) + float(np.sum(d * d))) / sxx
    scale_change = 0.0
    if problem.model == "similarity":
        scale_change = s2_minus_1 / (1.0 + np.sqrt(1.0 + s2_minus_1))
    H = (x + d).T @ x  # sum x'_a x_a^T; R maximises tr(R^T H)
    U, _, Vt = np.linalg.svd(H)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])  # a rotation, not a reflection
    rotvec = Rotation.from_matrix(U @ D @ Vt).as_rotvec()
    dq = quaternion_increment(scale_change, rotvec)
    # tau = mean(x') - S mean(x) = mean(d) - (S - I) mean(x)
    s_minus_i = scale_rotation_minus_identity(dq)
    tau = problem.displacement.mean(axis=0) - s_minus_i @ problem.source.mean(axis=0)
    return np.concatenate([dq, tau])
