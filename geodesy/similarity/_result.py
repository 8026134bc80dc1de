"""The result of a similarity estimate and the propagation of its uncertainty."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike

from geodesy._typing import FloatArray
from geodesy.options import Covariance, Method, TransformModel, Uncertainty
from geodesy.rotation import (
    IDENTITY_QUATERNION,
    quaternion_derivative_matrices,
    quaternion_jacobian,
)
from geodesy.similarity._uncertainty import PPB
from geodesy.similarity.transform import Similarity

PARAMETER_NAMES: tuple[str, ...] = (
    "tx_m",
    "ty_m",
    "tz_m",
    "rx_mas",
    "ry_mas",
    "rz_mas",
    "scale_change_ppb",
)
"""Order and units of :attr:`SimilarityResult.covariance` and ``sigmas``: origin
translation (m), rotation-vector components (mas), scale change ``(s - 1) 1e9`` (ppb),
position-vector convention."""


@dataclass(frozen=True)
class SimilarityResult:
    """A fitted 3-D similarity ``target = scale * rotation_matrix @ source + translation``.

    Position-vector convention (EPSG method 1033/9606): the transformation moves
    points of epoch 1 (``source``, "from") onto epoch 2 (``target``, "to");
    a positive rotation turns counter-clockwise about its axis.

    Attributes
    ----------
    method : str
        Estimator used.
    transformation : Similarity
        The fitted transformation as a value, to apply, invert (``inv``), compose
        (``@``), print as a matrix or a PROJ pipeline. The eight attributes below up to
        ``quaternion_increment`` are read from it.
    translation : (3,) ndarray
        Translation at the frame origin (m).
    scale : float
        Scale factor ``s`` (dimensionless); exactly 1 when ``model`` fixes it.
    scale_change_ppb : float
        ``(s - 1) * 1e9`` (ppb); exactly 0 when ``model`` fixes the scale.
    rotation_matrix : (3, 3) ndarray
        Rotation ``R`` (orthonormal, det +1).
    rotation_vector_mas : (3,) ndarray
        ``angle * axis`` (mas): the rx, ry, rz of :data:`PARAMETER_NAMES`. These are
        rotation-vector components, not the sequential angles of PROJ's ``+exact``.
    rotation_axis : (3,) ndarray
        Unit rotation axis (zero vector if the angle is exactly zero).
    rotation_angle_deg : float
        Rotation angle about ``rotation_axis``, in [0, 180] (degrees).
    quaternion_increment : (4,) ndarray
        ``q - (1, 0, 0, 0)`` for the unnormalised quaternion ``q = (q0, q1, q2, q3)``
        of seed eq. (3), ``|q|^2 = s``; kept as an increment so that ``S - I`` keeps
        full precision (see :attr:`quaternion`).
    covariance : (7, 7) ndarray
        A-priori covariance (input covariances taken as absolute) of
        (tx, ty, tz [m], rx, ry, rz [mas], scale change [ppb]); the KCR lower
        bound for the ML methods, the sandwich covariance for ``"isotropic"``.
    rotation_axis_covariance : (3, 3) ndarray
        Covariance of ``rotation_axis`` (dimensionless^2, rank 2).
    rotation_angle_sigma_deg : float
        Standard deviation of ``rotation_angle_deg`` (degrees).
    centroid : (3,) ndarray
        Centroid of the source stations (m).
    centroid_displacement : (3,) ndarray
        Motion of the network centre, ``S c + t - c`` (m).
    centroid_form_covariance : (7, 7) ndarray
        A-priori covariance of the Molodensky-Badekas form (rotation and scale
        about ``centroid``): centroid displacement dX, dY, dZ [m], rx, ry, rz
        [mas], scale change [ppb]. Rotation and scale are those of the origin form.
    cost : float
        ``J = 1/2 sum e^T W e`` (seed eq. 9) with the covariances as given
        (dimensionless; the seed's printed J uses covariances in units of 1e-8 m^2,
        i.e. is 1e-8 times this value when the inputs are in m^2).
    dof : int
        Degrees of freedom ``3n - m``, ``m`` = 7, 6 or 3 parameters of ``model``.
    model : str
        ``"similarity"``, ``"rigid"`` or ``"translation"``.
    iterations : int
        Iterations carried out (0 for ``"isotropic"``).
    converged : bool
        Whether the convergence test was met.
    cost_trace : tuple of float
        J at the initial value and after every iteration.
    residuals : (n, 3) ndarray
        ``target - (S source + t)`` per station (m).
    source_adjusted, target_adjusted : (n, 3) ndarray
        ML estimates of the true positions of both epochs (m), seed eq. (6).
    combined_covariance : (n, 3, 3) ndarray
        ``S V[r] S^T + V[r']`` per station (m^2): the covariance of the misclosure
        ``target - (S source + t)`` at the true parameters.
    residual_covariance : (n, 3, 3) ndarray
        Covariance of the fitted ``residuals`` (m^2),
        ``combined_covariance - A Sigma A^T`` (the adjustment's, not the input's).
    normal_matrix_condition : float
        Condition number of the Jacobi-scaled 7x7 normal matrix at the solution: the
        information matrix ``sum A^T W A`` of the ML methods, the unit-weight ``sum A^T A``
        that ``"isotropic"`` solves.
    conditioned : bool
        Whether the computation was centred, scaled and in displacement form.
    uncertainty : {"apriori", "aposteriori"}
        Which covariance :attr:`reported_covariance` and :attr:`reported_sigmas`
        give (the ``uncertainty`` option of the estimate).
    covariance_model : {"blocks", "full"}
        Whether the fit used per-station blocks only or the full covariances
        (cross-station and cross-epoch correlations). ``combined_covariance`` and
        ``residual_covariance`` are per-station blocks either way (of the full
        matrices for ``"full"``).
    """

    method: Method
    transformation: Similarity
    covariance: FloatArray
    rotation_axis_covariance: FloatArray
    rotation_angle_sigma_deg: float
    centroid: FloatArray
    centroid_displacement: FloatArray
    centroid_form_covariance: FloatArray
    cost: float
    dof: int
    model: TransformModel
    iterations: int
    converged: bool
    cost_trace: tuple[float, ...]
    residuals: FloatArray
    source_adjusted: FloatArray
    target_adjusted: FloatArray
    normal_matrix_condition: float
    conditioned: bool
    uncertainty: Uncertainty = "apriori"
    covariance_model: Covariance = "blocks"
    # Internal parameterisation, kept for transform_covariance(): (dq, tau) covariance in
    # conditioned units and the conditioning (centre in m, length in m).
    _theta_covariance: FloatArray = field(repr=False, default_factory=lambda: np.zeros((7, 7)))
    _centre: FloatArray = field(repr=False, default_factory=lambda: np.zeros(3))
    _length: float = field(repr=False, default=1.0)
    # the per-station (n, 3, 3) blocks, computed when first read: most callers (a batch,
    # the monitoring of many epochs, an isotropic estimate of 100,000 stations) never do
    _combined_covariance: Callable[[], FloatArray] = field(
        repr=False, compare=False, default=lambda: np.zeros((0, 3, 3))
    )
    _residual_covariance: Callable[[], FloatArray] = field(
        repr=False, compare=False, default=lambda: np.zeros((0, 3, 3))
    )

    def __post_init__(self) -> None:
        for value in vars(self).values():
            if isinstance(value, np.ndarray):
                value.flags.writeable = False

    @cached_property
    def combined_covariance(self) -> FloatArray:
        """``S V[r] S^T + V[r']`` per station (n, 3, 3), m^2 (see the class docstring)."""
        return _read_only(self._combined_covariance())

    @cached_property
    def residual_covariance(self) -> FloatArray:
        """Covariance of the fitted residuals per station (n, 3, 3), m^2 (see the class
        docstring)."""
        return _read_only(self._residual_covariance())

    # The transformation's parts, read from the value; the rigid and translation models fix
    # the scale, so theirs is exactly 1 (the increment of a unit quaternion leaves rounding).
    @property
    def translation(self) -> FloatArray:
        """Translation at the frame origin (3,), m."""
        return self.transformation.translation

    @property
    def quaternion_increment(self) -> FloatArray:
        """``q - (1, 0, 0, 0)`` (4,) of the unnormalised quaternion (see the class docstring)."""
        return self.transformation.quaternion_increment

    @property
    def scale_change_ppb(self) -> float:
        """``(s - 1) * 1e9`` (ppb); exactly 0 for the rigid and translation models."""
        return PPB * self.transformation.scale_change if self.model == "similarity" else 0.0

    @property
    def scale(self) -> float:
        """Scale factor ``s`` (dimensionless); exactly 1 for the rigid and translation models."""
        return 1.0 + self.transformation.scale_change if self.model == "similarity" else 1.0

    @cached_property
    def rotation_matrix(self) -> FloatArray:
        """Rotation ``R`` (3, 3), orthonormal, det +1."""
        return _read_only(self.transformation.rotation_matrix)

    @cached_property
    def rotation_vector_mas(self) -> FloatArray:
        """``angle * axis`` (3,), mas: the rx, ry, rz of :data:`PARAMETER_NAMES`."""
        return _read_only(self.transformation.rotation_vector_mas)

    @cached_property
    def rotation_axis(self) -> FloatArray:
        """Unit rotation axis (3,); the zero vector if the angle is exactly zero."""
        return _read_only(self.transformation.rotation_axis)

    @property
    def rotation_angle_deg(self) -> float:
        """Rotation angle about :attr:`rotation_axis`, in [0, 180] (degrees)."""
        return self.transformation.rotation_angle_deg

    @property
    def parameters(self) -> FloatArray:
        """(tx, ty, tz [m], rx, ry, rz [mas], scale change [ppb]), order of PARAMETER_NAMES."""
        return np.concatenate([self.translation, self.rotation_vector_mas, [self.scale_change_ppb]])

    @property
    def quaternion(self) -> FloatArray:
        """Unnormalised quaternion ``(q0, q1, q2, q3)`` (4,) of seed eq. (3), ``|q|^2 = s``."""
        return IDENTITY_QUATERNION + self.quaternion_increment

    @property
    def sigmas(self) -> FloatArray:
        """A-priori standard deviations (7,), units of :data:`PARAMETER_NAMES`."""
        return np.sqrt(np.diag(self.covariance))

    @property
    def variance_factor(self) -> float:
        """A-posteriori variance factor ``2 J / dof``, ``dof = 3n - m`` (dimensionless)."""
        return 2.0 * self.cost / self.dof

    @property
    def covariance_aposteriori(self) -> FloatArray:
        """``covariance`` scaled by the variance factor (input covariances taken as relative)."""
        return self.variance_factor * self.covariance

    @property
    def sigmas_aposteriori(self) -> FloatArray:
        """A-posteriori standard deviations (7,), units of :data:`PARAMETER_NAMES`."""
        return np.sqrt(np.diag(self.covariance_aposteriori))

    @property
    def reported_factor(self) -> float:
        """The factor applied to the a-priori covariances: 1, or the variance factor."""
        return self.variance_factor if self.uncertainty == "aposteriori" else 1.0

    @property
    def reported_covariance(self) -> FloatArray:
        """``covariance`` or ``covariance_aposteriori``, as ``uncertainty`` says."""
        return self.reported_factor * self.covariance

    @property
    def reported_sigmas(self) -> FloatArray:
        """Standard deviations (7,) of :attr:`reported_covariance`, units of PARAMETER_NAMES."""
        return np.sqrt(np.diag(self.reported_covariance))

    @property
    def centroid_form_parameters(self) -> FloatArray:
        """Molodensky-Badekas parameters (dX, dY, dZ [m], rx, ry, rz [mas], scale change [ppb])."""
        return np.concatenate(
            [self.centroid_displacement, self.rotation_vector_mas, [self.scale_change_ppb]]
        )

    @property
    def centroid_displacement_covariance(self) -> FloatArray:
        """Covariance (3, 3) of ``centroid_displacement`` (m^2)."""
        return self.centroid_form_covariance[:3, :3]

    @property
    def centroid_displacement_sigma(self) -> FloatArray:
        """A-priori standard deviations of ``centroid_displacement`` (3,), m."""
        return np.sqrt(np.diag(self.centroid_displacement_covariance))

    def transform(self, points: ArrayLike) -> FloatArray:
        """Apply the similarity to epoch-1 points.

        Parameters
        ----------
        points : (..., 3) array_like
            ECEF coordinates (m).

        Returns
        -------
        (..., 3) ndarray
            ``scale * R @ p + translation`` (m), evaluated as
            ``p + (S - I) p + t`` to keep the small motion exact.
        """
        return self.transformation(points)

    def transform_covariance(self, points: ArrayLike) -> FloatArray:
        """Covariance (n, 3, 3), m^2, of :meth:`transform` of error-free points.

        ``A Sigma A^T`` with ``A_a = [U(x_a), I]`` (seed eq. 16) at the estimate: the
        part of a predicted position's uncertainty due to the estimated parameters.
        Add the points' own propagated covariance for a full prediction.

        Parameters
        ----------
        points : (n, 3) array_like
            ECEF coordinates (m) of epoch-1 points.
        """
        A = self.transform_jacobian(points)
        return A @ self._theta_covariance @ A.swapaxes(1, 2)

    @property
    def theta_covariance(self) -> FloatArray:
        """(7, 7) covariance of the internal parameters ``theta = (dq, tau)``: the
        quaternion increment and the conditioned translation ``tau = ((S - I) c + t) / L``
        (dimensionless; :mod:`geodesy.conditioning`). With :meth:`transform_jacobian` it
        propagates to any quantity of the transformation without the singularities of
        the reported (axis-angle) parameters."""
        return self._theta_covariance

    def transform_jacobian(self, points: ArrayLike) -> FloatArray:
        """``d(S x + t) / d theta`` (n, 3, 7) at ``points`` (n, 3), m, in m per unit of
        the internal parameters ``theta`` (:attr:`theta_covariance`)."""
        x = (np.atleast_2d(np.asarray(points, dtype=float)) - self._centre) / self._length
        Q = quaternion_derivative_matrices(self.quaternion)
        U = quaternion_jacobian(Q, x)
        A = np.concatenate([U, np.broadcast_to(np.eye(3), (x.shape[0], 3, 3))], axis=2)
        return self._length * A

    def to_proj_pipeline(self) -> str:
        """:meth:`Similarity.to_proj_pipeline` of :attr:`transformation`."""
        return self.transformation.to_proj_pipeline()


def _read_only(a: FloatArray) -> FloatArray:
    a.flags.writeable = False
    return a
