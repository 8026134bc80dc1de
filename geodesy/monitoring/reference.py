"""Reference models of a monitoring network: where each station is expected at an epoch.

A network analyses every epoch against a reference (:func:`geodesy.analyze_deformation`:
the similarity between reference and epoch, the stable-point detection, the station
tests). The reference model says what that reference is (network option
``reference.model``):

* ``"epoch"``: one reference epoch, the same for every later epoch (a
  :class:`~geodesy.stations.StationSet`; nothing here);
* ``"mean"``: each station's weighted mean position over a training window, for
  structures that do not move (one noisy day no longer decides the reference);
* ``"trajectory"``: each station's trajectory (position, velocity, annual and
  semi-annual terms, its steps) fitted over the training window with a noise model
  (:func:`geodesy.timeseries.fit_trajectory`), predicted at each later epoch with its
  prediction covariance (:meth:`geodesy.timeseries.Trajectory.predict`);
* ``"velocities"``: positions and velocities supplied, not fitted: a SINEX solution
  (:class:`SolutionReference`) or a station velocity CSV (:class:`VelocityTable`).

:meth:`ReferenceModel.at` gives the expected positions at epochs as station sets whose
covariances are the prediction covariances: the analysis of an epoch against them adds
the uncertainty of the expectation to the reference side, and a station's displacement
is its deviation from its own expected position (relative to the similarity of the
other stable stations). Stations are predicted independently (no cross-station
covariance on the reference side).
"""

from __future__ import annotations

import datetime as dt
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, get_args

import numpy as np

from geodesy._typing import FloatArray
from geodesy.epochs import EpochLike, decimal_year, parse_epoch
from geodesy.exceptions import InputShapeError, OptionError
from geodesy.monitoring.solutions import SolutionReference, VelocityTable, enu_rotation
from geodesy.stations import StationSet
from geodesy.timeseries.model import NoiseModel, Trajectory
from geodesy.timeseries.trajectory import MIN_RECORDS

ReferenceModelName = Literal["epoch", "mean", "trajectory", "velocities"]


REFERENCE_MODELS: tuple[ReferenceModelName, ...] = get_args(ReferenceModelName)


DEFAULT_NOISE: NoiseModel = "flicker+white"
"""Noise model of the trajectories. A training window is short (two years, say), and over
it the spectral index of ``"powerlaw+white"`` is poorly determined: on the synthetic
moving network (:func:`geodesy.samples.synthetic_moving_network`, flicker noise, 2 years)
it went to -0.1 to -0.3 on most components and 5 of 36 velocities were off by more than
3.5 of their sigmas (worst 4.6); with the index fixed at flicker, the worst was 3.0."""


MIN_MEAN_EPOCHS = 3
"""Fewest epochs in the training window a station's mean position is taken from."""


MIN_TRAJECTORY_EPOCHS = MIN_RECORDS


MIN_TRAJECTORY_SPAN_YR = 1.0
"""Shortest training span of a trajectory (yr): its annual term needs a whole cycle."""


@dataclass(frozen=True)
class TrainingWindow:
    """The epochs a reference model is fitted on: ``start <= epoch <= end`` (decimal years).

    Examples
    --------
    >>> w = TrainingWindow.parse("2015-01-01/2016-12-31")
    >>> w.contains(2016.0), w.end
    (True, 2017.0)
    """

    start: float
    end: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.start) and np.isfinite(self.end) and self.start < self.end):
            raise OptionError(
                f"training window: need start < end, got {self.start!r} to {self.end!r}."
            )

    @classmethod
    def parse(cls, text: str) -> TrainingWindow:
        """``"START/END"``, each an ISO date or a decimal year (see :meth:`between`)."""
        start, sep, end = text.partition("/")
        if not sep:
            raise OptionError(f"training window: expected START/END, got {text!r}.")
        return cls.between(start.strip(), end.strip())

    @classmethod
    def between(cls, start: EpochLike, end: EpochLike) -> TrainingWindow:
        """From ``start`` to ``end``; an end given as a date (``"2012-12-31"``) means the
        whole of that day, as one reads it: up to 00:00 of the next."""
        last = parse_epoch(end)
        if isinstance(end, str) and len(end.strip()) == 10 and end.strip()[4] == "-":
            day = dt.date.fromisoformat(end.strip()) + dt.timedelta(days=1)
            last = decimal_year(day)
        return cls(parse_epoch(start), last)

    def contains(self, epoch: float) -> bool:
        return bool(self.start <= epoch <= self.end)


@dataclass(frozen=True)
class MeanReference:
    """A station's weighted mean position over the training window.

    ``cov_m2`` is ``(sum W_i)^-1`` scaled by the epochs' scatter about the mean,
    ``max(1, chi2 / dof)``; with time-correlated noise even that is optimistic.
    """

    station: str
    xyz_m: FloatArray
    cov_m2: FloatArray
    epochs: int

    def predict(self, epochs: FloatArray) -> tuple[FloatArray, FloatArray]:
        q = len(epochs)
        return np.broadcast_to(self.xyz_m, (q, 3)), np.broadcast_to(self.cov_m2, (q, 3, 3))

    def as_dict(self) -> dict[str, Any]:
        return {
            "kind": "mean",
            "station": self.station,
            "xyz_m": self.xyz_m.tolist(),
            "cov_m2": self.cov_m2.tolist(),
            "epochs": self.epochs,
        }


@dataclass(frozen=True)
class TrajectoryReference:
    """A station's trajectory, in East/North/Up about ``origin_xyz_m`` (ECEF, m)."""

    station: str
    origin_xyz_m: FloatArray
    trajectory: Trajectory

    def predict(self, epochs: FloatArray) -> tuple[FloatArray, FloatArray]:
        enu, cov = self.trajectory.predict(epochs)
        R = enu_rotation(self.origin_xyz_m)
        return self.origin_xyz_m + enu @ R, np.einsum("ji,njk,kl->nil", R, cov, R)

    def as_dict(self) -> dict[str, Any]:
        return {
            "kind": "trajectory",
            "station": self.station,
            "origin_xyz_m": self.origin_xyz_m.tolist(),
            "trajectory": self.trajectory.as_dict(),
        }

    @property
    def velocity_enu_mm_per_yr(self) -> tuple[FloatArray, FloatArray]:
        """Velocity (3,) and its standard deviation (3,), E, N, U, mm/yr."""
        return self.trajectory.velocity_mm_per_yr, self.trajectory.velocity_sigma_mm_per_yr


StationReference = MeanReference | TrajectoryReference


def station_reference_from_dict(values: Mapping[str, Any]) -> StationReference:
    """The station reference an ``as_dict()`` gave."""
    kind = values["kind"]
    if kind == "mean":
        return MeanReference(
            values["station"],
            np.array(values["xyz_m"]),
            np.array(values["cov_m2"]),
            int(values["epochs"]),
        )
    if kind == "trajectory":
        return TrajectoryReference(
            values["station"],
            np.array(values["origin_xyz_m"]),
            Trajectory.from_dict(values["trajectory"]),
        )
    raise OptionError(f"station reference: unknown kind {kind!r}.")


@dataclass(frozen=True)
class ReferenceModel:
    """Where every station of a network is expected, at any epoch.

    Attributes
    ----------
    model : {"mean", "trajectory"}
    stations : tuple of StationReference
        One per station that has a model, in id order.
    no_model : mapping of str to str
        Stations of the training window without a model, and why (how little data).
    frame : str or None
        Reference frame of the positions.
    """

    model: ReferenceModelName
    stations: tuple[StationReference, ...]
    no_model: Mapping[str, str] = field(default_factory=dict)
    frame: str | None = None

    @property
    def ids(self) -> tuple[str, ...]:
        return tuple(s.station for s in self.stations)

    def at(self, epochs: Sequence[float] | FloatArray) -> list[StationSet]:
        """The expected positions (ECEF, m) and their prediction covariances (m^2) of every
        station with a model, one station set per epoch (decimal years).

        One prediction per station covers all the epochs (a backfill asks once).
        """
        t = np.asarray(epochs, dtype=float).reshape(-1)
        if not self.stations:
            raise InputShapeError(
                f"the {self.model} reference has no station with a model: "
                + "; ".join(f"{k}: {v}" for k, v in self.no_model.items())
            )
        predicted = [s.predict(t) for s in self.stations]
        xyz = np.stack([p[0] for p in predicted], axis=1)  # (q, n, 3)
        cov = np.stack([p[1] for p in predicted], axis=1)  # (q, n, 3, 3)
        n = len(self.stations)
        return [
            StationSet(
                self.ids,
                xyz[k],
                cov[k],
                np.full(n, t[k]),
                frame=self.frame,
                source=f"{self.model} reference at {t[k]:.5f}",
            )
            for k in range(len(t))
        ]

    def as_dict(self) -> dict[str, Any]:
        return {
            "model": self.model,
            "stations": [s.as_dict() for s in self.stations],
            "no_model": dict(self.no_model),
            "frame": self.frame,
        }

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> ReferenceModel:
        return cls(
            values["model"],
            tuple(station_reference_from_dict(s) for s in values["stations"]),
            dict(values["no_model"]),
            values["frame"],
        )


ExpectedPositions = ReferenceModel | SolutionReference | VelocityTable
"""A reference that gives each station's expected position at any epoch (``.at``)."""
