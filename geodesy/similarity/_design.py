"""The design matrix ``A_a = [U(p_a), I]`` (eqs. 16, 31), kept implicit.

``U(p) = d(S p)/dq`` is linear in the point: ``U(p)[r, i] = sum_k p_k M[k, r, i]`` with
``M[k, r, i] = 2 Q_i[r, k]``. So the products the iterations need never form the
(n, 3, 7) stack: ``A delta`` is one (n, 3) x (3, 3) product, ``A^T u`` contracts the
(3, 3) moment ``p^T u``, and with per-station weights ``A^T W A`` needs only the
moments ``sum p p^T (x) W``, ``sum p (x) W`` and ``sum W`` (one BLAS product each,
:meth:`geodesy.similarity._weights.BlockWeights.normal`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from geodesy._typing import FloatArray
from geodesy.rotation import quaternion_jacobian_matrix


@dataclass(frozen=True)
class Design:
    """``A_a = [U(p_a), I]`` (..., n, 3, 7) of the points ``p`` (..., n, 3) at ``Q``
    (..., 4, 3, 3); the leading axes, if any, are a batch of problems.

    Attributes
    ----------
    M : (..., 3, 3, 4) ndarray
        ``M[k, r, i] = 2 Q_i[r, k]``.
    points : (..., n, 3) ndarray
        The points ``U`` is built on (the data or the ML true positions), conditioned.
    """

    M: FloatArray
    points: FloatArray

    @classmethod
    def of(cls, Q: FloatArray, points: FloatArray) -> Design:
        return cls(quaternion_jacobian_matrix(Q).reshape(*Q.shape[:-3], 3, 3, 4), points)

    def dense(self) -> FloatArray:
        """The stack ``A`` (..., n, 3, 7)."""
        stations = self.points.shape[:-1]
        U = (self.points @ self.M.reshape(*self.M.shape[:-3], 3, 12)).reshape(*stations, 3, 4)
        return np.concatenate([U, np.broadcast_to(np.eye(3), (*stations, 3, 3))], axis=-1)

    def apply(self, delta: FloatArray) -> FloatArray:
        """``A delta`` (..., n, 3) for ``delta`` (..., 7)."""
        motion = (self.M @ delta[..., None, :4, None])[..., 0]  # (..., 3, 3) [k, r]
        return self.points @ motion + delta[..., None, 4:]

    def transpose_apply(self, u: FloatArray) -> FloatArray:
        """``A^T u = sum_a A_a^T u_a`` (..., 7) for ``u`` (..., n, 3): the right-hand side
        of eqs. (23), (37), (43) with ``u = W e``."""
        moment = self.points.swapaxes(-1, -2) @ u  # (..., 3, 3) [k, r]
        b_q = np.einsum("...kri,...kr->...i", self.M, moment)
        return np.concatenate([b_q, u.sum(axis=-2)], axis=-1)
