"""A station's expected position over time (its track), interpolated between nodes for
the series plots."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from geodesy._typing import FloatArray
from geodesy.monitoring.reference import ExpectedPositions, ReferenceModel
from geodesy.monitoring.solutions import enu_rotation
from geodesy.stations import StationSet


@dataclass(frozen=True)
class ExpectedTrack:
    """Where a reference expects one station over epochs, in its local frame.

    Attributes
    ----------
    epochs : (q,) float
        Decimal years.
    offset_m : (q, 3) float
        Expected position minus the expected position at ``epochs[0]``, m, in East,
        North, Up at that position (``axes="enu"``) or in the coordinate axes (``"xyz"``).
    sigma_m : (q, 3) float
        Standard deviations of the expected position (the prediction), m, same axes.
    origin_xyz_m : (3,) float
        The expected position at ``epochs[0]``, m.
    """

    epochs: FloatArray
    offset_m: FloatArray
    sigma_m: FloatArray
    origin_xyz_m: FloatArray


def expected_track(
    reference: StationSet | ExpectedPositions,
    station: str,
    epochs: Sequence[float] | FloatArray,
    *,
    axes: Literal["enu", "xyz"] = "enu",
) -> ExpectedTrack | None:
    """The expected position of ``station`` at ``epochs`` (decimal years): constant for a
    reference epoch, the model's prediction otherwise. None when the reference has no
    such station (or no model for it)."""
    t = np.asarray(epochs, dtype=float).reshape(-1)
    if isinstance(reference, StationSet):
        if station not in reference.ids:
            return None
        k = reference.ids.index(station)
        xyz = np.repeat(reference.xyz[k][None], len(t), axis=0)
        cov = np.repeat(reference.cov[k][None], len(t), axis=0)
    elif isinstance(reference, ReferenceModel):  # this station's prediction alone
        if station not in reference.ids:
            return None
        xyz, cov = reference.stations[reference.ids.index(station)].predict(t)
    else:
        # a solution's x(t) is linear and C(t) quadratic in t: three epochs give them
        # exactly at every epoch (Lagrange), one SINEX propagation each
        nodes = t.min() + np.array([0.0, 1.0, 2.0])
        sets = reference.at(nodes)
        if station not in sets[0].ids:
            return None
        k = sets[0].ids.index(station)
        weights = _lagrange(nodes, t)  # (q, 3)
        xyz = weights @ np.stack([s.xyz[k] for s in sets])
        cov = np.einsum("qj,jab->qab", weights, np.stack([s.cov[k] for s in sets]))
    R = enu_rotation(xyz[0]) if axes == "enu" else np.eye(3)
    offset = (xyz - xyz[0]) @ R.T
    sigma = np.sqrt(np.einsum("ij,qjk,ik->qi", R, cov, R))
    return ExpectedTrack(t, offset, sigma, xyz[0])


def _lagrange(nodes: FloatArray, t: FloatArray) -> FloatArray:
    """Weights (q, 3) of the quadratic through three ``nodes`` at the epochs ``t``."""
    w = np.ones((len(t), 3))
    for j in range(3):
        for m in range(3):
            if m != j:
                w[:, j] *= (t - nodes[m]) / (nodes[j] - nodes[m])
    return w
