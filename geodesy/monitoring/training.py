"""Fitting a reference model on the epochs of its training window: each station's mean
position or trajectory."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from geodesy._typing import FloatArray
from geodesy.exceptions import GeodesyError, InputShapeError, OptionError
from geodesy.monitoring.reference import (
    DEFAULT_NOISE,
    MIN_MEAN_EPOCHS,
    MIN_TRAJECTORY_EPOCHS,
    MIN_TRAJECTORY_SPAN_YR,
    MeanReference,
    ReferenceModel,
    ReferenceModelName,
    StationReference,
    TrajectoryReference,
)
from geodesy.stations import StationSet
from geodesy.timeseries.model import NoiseModel
from geodesy.timeseries.outliers import screen_outliers
from geodesy.timeseries.series import TimeSeries, days_since_first, enu_from_ecef
from geodesy.timeseries.trajectory import fit_trajectory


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
