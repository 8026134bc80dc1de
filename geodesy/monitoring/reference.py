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
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, get_args

import numpy as np

from geodesy._typing import FloatArray
from geodesy.epochs import EpochLike, decimal_year, parse_epoch
from geodesy.exceptions import GeodesyError, InputShapeError, OptionError
from geodesy.frames import ecef2enu_matrix, ecef2geodetic
from geodesy.io.csv import read_velocity_csv
from geodesy.io.sinex import SinexSolution, sinex_stations
from geodesy.stations import StationSet
from geodesy.timeseries.model import NoiseModel, Trajectory
from geodesy.timeseries.outliers import screen_outliers
from geodesy.timeseries.series import TimeSeries, days_since_first, enu_from_ecef
from geodesy.timeseries.trajectory import MIN_RECORDS, fit_trajectory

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
        R = _enu_rotation(self.origin_xyz_m)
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
            R = _enu_rotation(a.xyz[k])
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


ExpectedPositions = ReferenceModel | SolutionReference | VelocityTable
"""A reference that gives each station's expected position at any epoch (``.at``)."""


@dataclass(frozen=True)
class _Positions:
    """One station's positions over the training window."""

    epochs: FloatArray
    xyz: FloatArray
    cov: FloatArray


def _by_station(training: Sequence[StationSet]) -> dict[str, _Positions]:
    """The training epochs regrouped per station, in epoch order."""
    rows: dict[str, list[tuple[float, FloatArray, FloatArray]]] = {}
    for sset in training:
        epoch = sset.epoch
        if epoch is None:
            raise InputShapeError(f"{sset.source or 'a training epoch'}: the epoch is unknown.")
        t = np.where(np.isfinite(sset.epochs), sset.epochs, epoch)
        for i, station in enumerate(sset.ids):
            rows.setdefault(station, []).append((float(t[i]), sset.xyz[i], sset.cov[i]))
    out = {}
    for station, r in sorted(rows.items()):
        r.sort(key=lambda row: row[0])
        out[station] = _Positions(
            np.array([x[0] for x in r]), np.array([x[1] for x in r]), np.array([x[2] for x in r])
        )
    return out


def fit_reference(
    training: Sequence[StationSet],
    model: ReferenceModelName,
    *,
    noise: NoiseModel = DEFAULT_NOISE,
    steps: Mapping[str, Sequence[float]] | None = None,
    progress: Callable[[int], object] | None = None,
) -> ReferenceModel:
    """Fit the ``"mean"`` or ``"trajectory"`` reference of every station of ``training``.

    Parameters
    ----------
    training : sequence of StationSet
        The epochs of the training window (any order), ECEF m and m^2.
    model : {"mean", "trajectory"}
    noise : str
        Noise model of the trajectories (:data:`geodesy.timeseries.NOISE_MODELS`;
        :data:`DEFAULT_NOISE`).
    steps : mapping of str to sequence of float, optional
        Epochs (decimal years) of each station's steps inside the window.
    progress : callable, optional
        Called with 1 after each station.

    Returns
    -------
    ReferenceModel
        Stations with too few epochs (fewer than :data:`MIN_MEAN_EPOCHS`; for a
        trajectory, fewer than :data:`MIN_TRAJECTORY_EPOCHS` or a span under
        :data:`MIN_TRAJECTORY_SPAN_YR`, or more than one epoch on a day) are in
        ``no_model`` with the reason.
    """
    if model not in ("mean", "trajectory"):
        raise OptionError(f"fit_reference: model must be mean or trajectory, got {model!r}.")
    frames = {s.frame for s in training}
    stations: list[StationReference] = []
    no_model: dict[str, str] = {}
    for station, p in _by_station(training).items():
        why = _too_little(model, p)
        if why is None:
            try:
                stations.append(
                    _mean(station, p)
                    if model == "mean"
                    else _trajectory(station, p, noise, (steps or {}).get(station, ()))
                )
            except GeodesyError as err:
                why = str(err)
        if why is not None:
            no_model[station] = why
        if progress is not None:
            progress(1)
    return ReferenceModel(
        model, tuple(stations), no_model, frames.pop() if len(frames) == 1 else None
    )


def _too_little(model: str, p: _Positions) -> str | None:
    """Why the station's training data cannot give a model, or None."""
    n, span = len(p.epochs), float(p.epochs[-1] - p.epochs[0])
    have = f"{n} epoch{'s' if n != 1 else ''} over {span:.2f} yr in the training window"
    if model == "mean":
        return None if n >= MIN_MEAN_EPOCHS else f"{have}; the mean needs {MIN_MEAN_EPOCHS}"
    if n < MIN_TRAJECTORY_EPOCHS or span < MIN_TRAJECTORY_SPAN_YR:
        return (
            f"{have}; the trajectory needs {MIN_TRAJECTORY_EPOCHS} over "
            f"{MIN_TRAJECTORY_SPAN_YR:g} yr"
        )
    if np.any(np.diff(days_since_first(p.epochs)) == 0):
        return f"{have}, some on the same day; the trajectory takes one epoch a day"
    return None


def _mean(station: str, p: _Positions) -> MeanReference:
    # about the first position: ECEF coordinates share their first 6 digits
    d = p.xyz - p.xyz[0]
    W = np.linalg.inv(p.cov)
    N = W.sum(axis=0)
    mean = np.linalg.solve(N, np.einsum("nij,nj->i", W, d))
    r = d - mean
    chi2 = float(np.einsum("ni,nij,nj->", r, W, r))
    dof = 3 * (len(d) - 1)
    factor = max(1.0, chi2 / dof)
    return MeanReference(station, p.xyz[0] + mean, factor * np.linalg.inv(N), len(d))


def _trajectory(
    station: str, p: _Positions, noise: NoiseModel, steps: Sequence[float]
) -> TrajectoryReference:
    origin = p.xyz[0]
    enu, cov = enu_from_ecef(p.xyz, p.cov, origin)
    series = TimeSeries(station, p.epochs, enu, cov, origin, source="training window")
    inside = [s for s in steps if p.epochs[0] < s <= p.epochs[-1]]
    # the correlated-noise fit weighs every record alike (it estimates the noise, not the
    # file's sigmas): a wild day of the window (KTBW on 2012-12-31: 0.3 m off, sigmas of
    # 0.6-2.3 m) would bend the line, so outliers go first (an IQR rule)
    series = screen_outliers(series, steps=inside)
    return TrajectoryReference(station, origin, fit_trajectory(series, noise=noise, steps=inside))


def _enu_rotation(xyz_m: FloatArray) -> FloatArray:
    lon, lat, _ = ecef2geodetic(np.asarray(xyz_m)[None])
    return ecef2enu_matrix(lon, lat)[0]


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
    R = _enu_rotation(xyz[0]) if axes == "enu" else np.eye(3)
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
