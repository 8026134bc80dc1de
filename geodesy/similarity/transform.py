"""The 3-D similarity as a value: apply it, invert it, compose it, print it for PROJ.

``x' = S x + t`` with ``S = s R = S(q)`` of the unnormalised quaternion ``q = (1, 0, 0, 0)
+ dq`` (seed 001 eq. 3), position-vector convention (EPSG 1033 / 9606): it
moves the points of epoch 1 ("from") onto epoch 2 ("to"). The value keeps the increment
``dq`` and the translation ``t``, never ``S`` itself, so that applying a motion of
millimetres to ECEF coordinates of 6,400 km (``x + (S - I) x + t``), inverting and
composing keep the motion's full relative precision.

Seed 001: T. Honda, H. Niitsuma, K. Kanatani, "Optimal computation of 3-D similarity:
Gauss-Newton vs. Gauss-Helmert", IPSJ SIG Technical Report (CVIM), 2011.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from geodesy._typing import FloatArray
from geodesy.exceptions import InputShapeError
from geodesy.rotation import (
    IDENTITY_QUATERNION,
    RAD2MAS,
    quaternion_increment,
    rotvec_from_quaternion,
    scale_rotation_matrix,
    scale_rotation_minus_identity,
)
from geodesy.similarity._uncertainty import PPB

ARCSEC_PER_MAS = 1e-3


def _hamilton(p: FloatArray, q: FloatArray) -> FloatArray:
    """The quaternion product ``p q`` (scalar first): ``S(p q) = S(p) S(q)``."""
    p0, pv, q0, qv = p[0], p[1:], q[0], q[1:]
    return np.concatenate([[p0 * q0 - pv @ qv], p0 * qv + q0 * pv + np.cross(pv, qv)])


@dataclass(frozen=True)
class Similarity:
    """``x' = s R x + t``: a 3-D similarity, position-vector convention.

    Parameters
    ----------
    quaternion_increment : (4,) array_like
        ``dq = q - (1, 0, 0, 0)`` of the unnormalised quaternion ``q`` (scalar first) with
        ``S(q) = |q|^2 R`` (seed 001 eq. 3); ``|q|^2`` is the scale.
    translation : (3,) array_like
        ``t`` at the origin of the coordinates (m).

    See Also
    --------
    geodesy.estimate_similarity : fits one; its result's ``transformation`` is this value.
    from_parameters : from the seven reported parameters.

    Examples
    --------
    >>> shift = Similarity.from_parameters([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    >>> turn = Similarity.from_parameters([0.0, 0.0, 0.0, 0.0, 0.0, 3.6e8, 0.0])  # 100 deg
    >>> both = shift @ turn  # turn first, then shift
    >>> bool(np.allclose(both([1.0, 0.0, 0.0]), shift(turn([1.0, 0.0, 0.0]))))
    True
    >>> bool(np.allclose(both.inv()(both([6.4e6, 1.0, 2.0])), [6.4e6, 1.0, 2.0], atol=1e-9))
    True
    """

    quaternion_increment: FloatArray
    translation: FloatArray

    def __post_init__(self) -> None:
        dq = np.array(self.quaternion_increment, dtype=float)
        t = np.array(self.translation, dtype=float)
        if (
            dq.shape != (4,)
            or t.shape != (3,)
            or not (np.isfinite(dq).all() and np.isfinite(t).all())
        ):
            raise InputShapeError(
                "Similarity: need a finite (4,) quaternion increment and a finite (3,) "
                f"translation, got shapes {dq.shape} and {t.shape}."
            )
        if not np.sum((dq + IDENTITY_QUATERNION) ** 2) > 0:
            raise InputShapeError("Similarity: the quaternion is zero (scale 0).")
        dq.flags.writeable = t.flags.writeable = False
        object.__setattr__(self, "quaternion_increment", dq)
        object.__setattr__(self, "translation", t)

    @classmethod
    def identity(cls) -> Similarity:
        """``x' = x``."""
        return cls(np.zeros(4), np.zeros(3))

    @classmethod
    def from_parameters(cls, parameters: ArrayLike) -> Similarity:
        """From (tx, ty, tz [m], rx, ry, rz [mas], scale change [ppb]): the order and units
        of :data:`~geodesy.similarity.PARAMETER_NAMES`; rx, ry, rz are the components of
        the rotation vector ``angle * axis``."""
        p = np.asarray(parameters, dtype=float)
        if p.shape != (7,):
            raise InputShapeError(f"Similarity.from_parameters: need 7 values, got {p.shape}.")
        dq = quaternion_increment(p[6] / PPB, p[3:6] / RAD2MAS)
        return cls(dq, p[:3])

    @property
    def quaternion(self) -> FloatArray:
        """``q = (1, 0, 0, 0) + dq`` (4,), scalar first, ``|q|^2 = s``."""
        return self.quaternion_increment + IDENTITY_QUATERNION

    @property
    def s_minus_i(self) -> FloatArray:
        """``S - I`` (3, 3), free of cancellation."""
        return scale_rotation_minus_identity(self.quaternion_increment)

    @property
    def scale(self) -> float:
        """``s = |q|^2`` (dimensionless)."""
        return 1.0 + self.scale_change

    @property
    def scale_change(self) -> float:
        """``s - 1 = 2 dq0 + |dq|^2`` (dimensionless), without cancellation."""
        dq = self.quaternion_increment
        return float(2.0 * dq[0] + dq @ dq)

    @property
    def rotation_matrix(self) -> FloatArray:
        """``R`` (3, 3), orthonormal, det +1."""
        return scale_rotation_matrix(self.quaternion) / self.scale

    @property
    def rotation_vector_mas(self) -> FloatArray:
        """``angle * axis`` (3,), mas."""
        return RAD2MAS * self._rotation_vector_rad

    @property
    def rotation_axis(self) -> FloatArray:
        """Unit rotation axis (3,); the zero vector if the angle is exactly zero."""
        w = self._rotation_vector_rad
        angle = float(np.linalg.norm(w))
        return w / angle if angle > 0 else np.zeros(3)

    @property
    def rotation_angle_deg(self) -> float:
        """Rotation angle about :attr:`rotation_axis`, in [0, 180] (degrees)."""
        return float(np.degrees(np.linalg.norm(self._rotation_vector_rad)))

    @cached_property
    def _rotation_vector_rad(self) -> FloatArray:
        # read by the three properties above and by the fit's records: computed once
        return rotvec_from_quaternion(self.quaternion)

    @property
    def parameters(self) -> FloatArray:
        """(tx, ty, tz [m], rx, ry, rz [mas], scale change [ppb]), as :meth:`from_parameters`
        takes them."""
        return np.concatenate(
            [self.translation, self.rotation_vector_mas, [PPB * self.scale_change]]
        )

    def __call__(self, points: ArrayLike) -> FloatArray:
        """``x' = x + (S - I) x + t`` of ``points`` (..., 3), m."""
        p = np.asarray(points, dtype=float)
        return p + p @ self.s_minus_i.T + self.translation

    def inv(self) -> Similarity:
        """The inverse: ``x = S^-1 (x' - t)``.

        ``q^-1 = conj(q) / |q|^2``; with ``|q|^2 = 1 + a`` its increment is
        ``((dq0 - a), -dv) / (1 + a)``, and ``t^-1 = -(t + (S^-1 - I) t)``: no ``1 - 1``.
        """
        dq = self.quaternion_increment
        a = self.scale_change
        inverse = np.concatenate([[dq[0] - a], -dq[1:]]) / (1.0 + a)
        t = self.translation
        return Similarity(inverse, -(t + scale_rotation_minus_identity(inverse) @ t))

    def __matmul__(self, other: Similarity) -> Similarity:
        """``self @ other``: ``other`` first, then ``self``.

        ``q = q1 q2`` has the increment ``dq1 + dq2 + dq1 dq2``, and
        ``t = t1 + t2 + (S1 - I) t2``.
        """
        if not isinstance(other, Similarity):
            return NotImplemented
        d1, d2 = self.quaternion_increment, other.quaternion_increment
        dq = d1 + d2 + _hamilton(d1, d2)
        t2 = other.translation
        return Similarity(dq, self.translation + t2 + self.s_minus_i @ t2)

    def as_matrix(self) -> FloatArray:
        """The (4, 4) homogeneous matrix ``[[S, t], [0, 1]]`` (m in the last column)."""
        M = np.eye(4)
        M[:3, :3] += self.s_minus_i
        M[:3, 3] = self.translation
        return M

    def to_proj_pipeline(self) -> str:
        """The similarity as a PROJ string for ``pyproj.Transformer.from_pipeline``.

        ``+proj=helmert`` in the position-vector convention with ``+exact``:
        PROJ builds ``R = R_x(rx) R_y(ry) R_z(rz)`` from three sequential angles,
        so rx, ry, rz here are those angles (arcsec), *not* the rotation-vector
        components of :attr:`rotation_vector_mas`; translations in m, scale in ppm.
        Digits are printed in full (``repr``) so that the pipeline reproduces
        :meth:`__call__` to well below a micrometre at ECEF scale.

        Returns
        -------
        str
        """
        angles = Rotation.from_matrix(self.rotation_matrix).as_euler("XYZ")
        rx, ry, rz = (float(a) * RAD2MAS * ARCSEC_PER_MAS for a in angles)
        tx, ty, tz = (float(v) for v in self.translation)
        s_ppm = PPB * self.scale_change * 1e-3
        return (
            f"+proj=helmert +x={tx!r} +y={ty!r} +z={tz!r} +rx={rx!r} +ry={ry!r} +rz={rz!r} "
            f"+s={s_ppm!r} +convention=position_vector +exact"
        )
