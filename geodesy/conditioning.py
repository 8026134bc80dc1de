"""Centring, scaling and displacement form: the cure for the cancellation of seed 001 sec. 8.

ECEF coordinates of a regional network share their first 4-5 digits and two epochs
differ in the last 2-3. The estimators therefore never see raw coordinates. With a
reference point ``c`` (default: the centroid of the source epoch) and a length
``L`` (the RMS distance of the source stations from their centroid) they work on

    x_a = (r_a - c) / L,     d_a = (r'_a - r_a) / L,     V / L^2,

where the displacement ``r'_a - r_a`` is formed in the original coordinates
first (the difference of two nearby doubles is exact). The model
``r' = S r + t`` becomes ``x' = S x + tau`` with ``x' = x + d`` and

    tau = ((S - I) c + t) / L,      t = L tau - (S - I) c,

so the residual ``e = d - (S - I) x - tau`` is a sum of small terms. The cost J
is dimensionless and unchanged by the scaling.

Seed 001: T. Honda, H. Niitsuma, K. Kanatani, "Optimal computation of 3-D similarity:
Gauss-Newton vs. Gauss-Helmert", IPSJ SIG Technical Report (CVIM), 2011.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from geodesy._typing import FloatArray
from geodesy.covariance import CombinedCovariance
from geodesy.options import TransformModel


def centroid(points: FloatArray) -> FloatArray:
    """The mean (3,) of ``points`` (n, 3), summed pairwise along contiguous columns: as
    exact as ``points.mean(axis=0)`` and ten times faster on (n, 3) arrays."""
    return np.ascontiguousarray(points.T).sum(axis=1) / points.shape[0]


@dataclass(frozen=True)
class ConditionedProblem:
    """Two epochs in the coordinates the estimators work in.

    Attributes
    ----------
    source : (n, 3) ndarray
        ``x = (r - c) / L`` (dimensionless).
    displacement : (n, 3) ndarray
        ``d = (r' - r) / L`` (dimensionless).
    target : (n, 3) ndarray
        ``x + d``; used only by the unconditioned (``exact=False``) residual.
    source_rows, target_rows : (6, n) ndarray
        The per-station covariance blocks divided by ``L^2``, as packed rows
        (:mod:`geodesy.packed`).
    centre : (3,) ndarray
        Reference point ``c`` (m).
    length : float
        Scale ``L`` (m).
    exact : bool
        ``True``: residuals from the displacement form (conditioned).
        ``False``: the seed's plain ``r' - S r - t`` on raw coordinates, kept to
        show the cancellation problem (``c = 0``, ``L = 1``).
    model : str
        Parameters estimated: ``"similarity"`` (7), ``"rigid"`` (6) or
        ``"translation"`` (3); see :mod:`geodesy.similarity._parameters`.
    full : CombinedCovariance or None
        The full (3n, 3n) covariances and cross covariance, when the estimate uses
        them (their scale is ``1 / L^2``); ``source_rows`` and ``target_rows`` are then
        their diagonal blocks.
    """

    source: FloatArray
    displacement: FloatArray
    target: FloatArray
    source_rows: FloatArray
    target_rows: FloatArray
    centre: FloatArray
    length: float
    exact: bool
    model: TransformModel = "similarity"
    full: CombinedCovariance | None = None

    @property
    def n(self) -> int:
        """Number of stations."""
        return self.source.shape[0]

    @cached_property
    def source_and_ones(self) -> FloatArray:
        """``[x, 1]`` (n, 4): the residual ``-(S - I) x - tau`` as one matrix product."""
        return np.hstack([self.source, np.ones((self.n, 1))])

    def translation_to_origin(self, tau: FloatArray, s_minus_i: FloatArray) -> FloatArray:
        """Origin translation ``t = L tau - (S - I) c`` (m) from the conditioned one."""
        return self.length * tau - s_minus_i @ self.centre


def condition(
    source: FloatArray,
    target: FloatArray,
    source_rows: FloatArray,
    target_rows: FloatArray,
    *,
    centre: FloatArray | None = None,
    enabled: bool = True,
    model: TransformModel = "similarity",
) -> ConditionedProblem:
    """Build the :class:`ConditionedProblem` of two epochs.

    Parameters
    ----------
    source, target : (n, 3) ndarray
        ECEF coordinates of epochs 1 and 2 (m).
    source_rows, target_rows : (6, n) ndarray
        The per-station covariances as packed rows (:mod:`geodesy.packed`), m^2 (not
        modified: the problem holds scaled copies).
    centre : (3,) ndarray, optional
        Reference point for centring (m); default the source centroid. The
        estimate does not depend on it.
    enabled : bool
        ``False`` keeps raw coordinates and the seed's plain residual.

    Returns
    -------
    ConditionedProblem
    """
    displacement = target - source  # exact for nearby doubles (Sterbenz)
    if not enabled:
        return ConditionedProblem(
            source=source,
            displacement=displacement,
            target=target,
            source_rows=source_rows,
            target_rows=target_rows,
            centre=np.zeros(3),
            length=1.0,
            exact=False,
            model=model,
        )
    mean = centroid(source)
    spread = source - mean
    length = float(np.sqrt(np.einsum("ij,ij->", spread, spread) / source.shape[0]))
    c = mean if centre is None else np.asarray(centre, dtype=float)
    x = spread if centre is None else source - c
    x /= length
    d = displacement
    d /= length
    return ConditionedProblem(
        source=x,
        displacement=d,
        target=x + d,
        source_rows=source_rows * length**-2,
        target_rows=target_rows * length**-2,
        centre=c,
        length=length,
        exact=True,
        model=model,
    )
