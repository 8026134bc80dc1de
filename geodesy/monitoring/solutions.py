"""References from velocities: a SINEX solution's positions and velocities, or a station
velocity table, propagated to any epoch with their covariance."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from geodesy._typing import FloatArray
from geodesy.exceptions import InputShapeError
from geodesy.frames import ecef2enu_matrix, ecef2geodetic
from geodesy.io.csv import read_velocity_csv
from geodesy.io.sinex import SinexSolution, sinex_stations
from geodesy.stations import StationSet


def enu_rotation(xyz_m: FloatArray) -> FloatArray:
    """The (3, 3) rotation from ECEF to East, North, Up at ``xyz_m`` ((3,), m, GRS80)."""
    lon, lat, _ = ecef2geodetic(np.asarray(xyz_m)[None])
    return ecef2enu_matrix(lon, lat)[0]


@dataclass(frozen=True)
class SolutionReference:
    """The ``"velocities"`` model: a SINEX solution's positions and velocities
    (``VELX/VELY/VELZ`` for every site), propagated to each epoch with their full
    covariance by :func:`geodesy.io.sinex_stations`: ``x(t) = x0 + v (t - t0)``,
    ``C(t) = Cxx + Cxv D + D Cvx + D Cvv D``, ``D = t - t0``.

    Raises
    ------
    InputShapeError
        A site without velocities, or a solution without its covariance matrix.
    """

    solution: SinexSolution

    def __post_init__(self) -> None:
        have = {(e.code, e.pt) for e in self.solution.estimates if e.type == "VELX"}
        sites = {(e.code, e.pt) for e in self.solution.estimates if e.type == "STAX"}
        missing = sorted(f"{c} {p}" for c, p in sites - have)
        if missing or self.solution.covariance is None:
            why = (
                f"sites without VELX/VELY/VELZ: {', '.join(missing)}"
                if missing
                else "no MATRIX_ESTIMATE (the velocities' covariance)"
            )
            raise InputShapeError(f"{self.solution.path}: the velocities model needs {why}.")

    def at(self, epochs: Sequence[float] | FloatArray) -> list[StationSet]:
        """The solution's positions propagated to each epoch (decimal years)."""
        return [
            sinex_stations(self.solution, epoch=float(t)) for t in np.asarray(epochs).reshape(-1)
        ]

    def velocities_enu_mm_per_yr(self) -> dict[str, tuple[FloatArray, FloatArray]]:
        """Each station's velocity (3,) and its standard deviations (3,), E, N, U, mm/yr.

        From the propagated positions a year apart (the solution's own velocity, exactly)
        and ``Cvv``, half the second difference of ``C(t)`` over a year (``C`` is
        quadratic in ``t``)."""
        t0 = self.solution.estimates[0].ref_epoch or 2000.0  # E, N, U at the solution's epoch
        a, b, c = self.at([t0, t0 + 1.0, t0 + 2.0])
        out = {}
        for k, station in enumerate(a.ids):
            R = enu_rotation(a.xyz[k])
            cvv = 0.5 * (a.cov[k] - 2.0 * b.cov[k] + c.cov[k])
            sigma = np.sqrt(np.maximum(np.diag(R @ cvv @ R.T), 0.0))
            out[station] = (1e3 * (R @ (b.xyz[k] - a.xyz[k])), 1e3 * sigma)
        return out


@dataclass(frozen=True)
class VelocityTable:
    """The ``"velocities"`` model from a station velocity CSV
    (:func:`geodesy.io.read_velocity_csv`): each station's position at its epoch ``t0``
    moved by a constant East, North, Up velocity, ``x(t) = x0 + v (t - t0)``,
    ``C(t) = Cxx + (t - t0)^2 Cvv``. Position and velocity are taken as uncorrelated
    (a table gives no ``Cxv``), ``Cvv`` is diagonal in E, N, U.

    Attributes
    ----------
    stations : StationSet
        Positions (ECEF, m), covariances (m^2) and epochs ``t0`` (decimal years).
    enu_velocity_mm_per_yr, enu_sigma_mm_per_yr : (N, 3) float
        Velocities and their standard deviations, East, North, Up, mm/yr.
    """

    stations: StationSet
    enu_velocity_mm_per_yr: FloatArray
    enu_sigma_mm_per_yr: FloatArray

    @classmethod
    def read(cls, path: str, *, frame: str | None = None) -> VelocityTable:
        """The table of a station velocity CSV file."""
        return cls(*read_velocity_csv(path, frame=frame))

    def at(self, epochs: Sequence[float] | FloatArray) -> list[StationSet]:
        """Every station's position propagated to each epoch (decimal years)."""
        s = self.stations
        lon, lat, _ = ecef2geodetic(s.xyz)
        R = ecef2enu_matrix(lon, lat)  # (n, 3, 3), ECEF -> ENU
        v = 1e-3 * np.einsum("nji,nj->ni", R, self.enu_velocity_mm_per_yr)  # ECEF, m/yr
        cvv = np.einsum("nji,nj,njk->nik", R, (1e-3 * self.enu_sigma_mm_per_yr) ** 2, R)
        t = np.asarray(epochs, dtype=float).reshape(-1)
        d = t[:, None] - s.epochs  # (q, n): years from each station's own epoch
        xyz = s.xyz + d[..., None] * v
        cov = s.cov + (d**2)[..., None, None] * cvv
        return [
            StationSet(
                s.ids,
                xyz[k],
                cov[k],
                np.full(len(s), t[k]),
                frame=s.frame,
                source=f"{s.source} at {t[k]:.5f}",
            )
            for k in range(len(t))
        ]

    def velocities_enu_mm_per_yr(self) -> dict[str, tuple[FloatArray, FloatArray]]:
        """Each station's velocity (3,) and its standard deviations (3,), E, N, U, mm/yr."""
        return {
            sid: (v, sd)
            for sid, v, sd in zip(
                self.stations.ids,
                self.enu_velocity_mm_per_yr,
                self.enu_sigma_mm_per_yr,
                strict=True,
            )
        }
