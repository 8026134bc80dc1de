"""Re-estimation of a fitted reference model as monitoring goes on
(network option ``reference.refit_every_days``).

A ``mean`` or ``trajectory`` model is fitted on its training window once, at the first
epoch after it (:func:`geodesy.monitoring.fit_reference`), and then extrapolated: its
prediction covariance grows with the distance from the window, and a velocity error
of a two-year fit becomes a drift of millimetres after some years. Re-estimation fits
the model again every ``D`` days, on *all* the data so far except the epochs at which
a station was held in alarm (:func:`refit_training`). Model ``k`` is fitted at the epoch
``T_k`` on the epochs before it and used from ``T_k`` until ``T_{k+1}``, the first epoch
at least ``D`` days after ``T_k`` (:func:`refit_starts`); epochs already decided keep
the states they got.

What it does to a slow creep: data that is not in alarm is data the model learns from.
A station that starts to creep off its trajectory reaches the warning level, then the
alarm level, at some rate; until it is held in alarm, every refit takes its creeping
epochs in, and the refitted velocity bends towards the creep, so the deviation falls
back and the alarm comes later, or, for a creep slow enough against ``D``, never: the
creep becomes the station's new trajectory. Without re-estimation such a creep is
found as soon as it crosses the alarm level; with it, the README's synthetic network
gives the numbers (S09, 12 mm/yr from year 3.5). Use it where the expected motion is
known to change slowly and an alarm is for what is faster than ``D`` days; leave it
off (the default) where a slow creep is what is watched for.

All functions are pure: a service stores what they return.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass

from geodesy.exceptions import InputShapeError
from geodesy.monitoring.persistence import Persistence, hold_states
from geodesy.monitoring.reference import (
    DEFAULT_NOISE,
    ReferenceModel,
    ReferenceModelName,
    TrainingWindow,
)
from geodesy.monitoring.states import State, Thresholds, station_states
from geodesy.monitoring.training import fit_reference
from geodesy.options import AnalysisOptions
from geodesy.reprocess import EpochAnalysis, analyze_epochs
from geodesy.stations import StationSet
from geodesy.timeseries.model import NoiseModel

DAYS_PER_YEAR = 365.25
"""Days of a decimal year, to compare ``refit_every_days`` with epochs."""
_DAY_TOLERANCE = 1e-6
"""Days: epochs one period apart are due despite the rounding of decimal years."""


def refit_due(fitted_epoch: float, epoch: float, every_days: float | None) -> bool:
    """Whether a model used since ``fitted_epoch`` is fitted again at ``epoch``
    (decimal years): at least ``every_days`` later (never when ``every_days`` is None).

    Examples
    --------
    >>> refit_due(2020.0, 2021.0, 365.25), refit_due(2020.0, 2020.5, 365.25)
    (True, False)
    """
    if every_days is None:
        return False
    return (epoch - fitted_epoch) * DAYS_PER_YEAR >= every_days - _DAY_TOLERANCE


def refit_starts(epochs: Sequence[float], every_days: float | None) -> list[int]:
    """Where each model starts among ``epochs`` (the epochs after the training window,
    increasing, decimal years): index 0, then each first epoch at least ``every_days``
    after the previous start.

    Examples
    --------
    >>> refit_starts([2020.0, 2020.3, 2020.6, 2021.0, 2021.7, 2022.1], 365.25)
    [0, 3, 5]
    """
    starts = [0] if len(epochs) else []
    for i, t in enumerate(epochs):
        if i and refit_due(epochs[starts[-1]], t, every_days):
            starts.append(i)
    return starts


def alarmed_stations(
    raw_states: Sequence[Mapping[str, State]], persistence: Persistence
) -> list[frozenset[str]]:
    """The stations held in alarm at each epoch.

    Parameters
    ----------
    raw_states : sequence of mapping of str to str
        Per epoch (in order), each station's raw state
        (:func:`geodesy.monitoring.station_states`, ``"training"`` in the window); a
        station absent from an epoch has no state there.
    persistence : Persistence

    Returns
    -------
    list of frozenset of str
        One per epoch: the stations whose held state (:func:`hold_states`) is alarm.

    Examples
    --------
    >>> raw = [{"A": "alarm", "B": "ok"}, {"A": "alarm"}, {"A": "ok", "B": "alarm"}]
    >>> alarmed_stations(raw, Persistence(2, 3))
    [frozenset(), frozenset({'A'}), frozenset({'A'})]
    """
    series: dict[str, list[tuple[int, State]]] = {}
    for k, states in enumerate(raw_states):
        for station, state in states.items():
            series.setdefault(station, []).append((k, state))
    out: list[set[str]] = [set() for _ in raw_states]
    for station, entries in series.items():
        held = hold_states([s for _, s in entries], persistence)
        for (k, _), h in zip(entries, held, strict=True):
            if h.state == "alarm":
                out[k].add(station)
    return [frozenset(s) for s in out]


def refit_training(
    epochs: Sequence[StationSet], alarmed: Sequence[Collection[str]]
) -> list[StationSet]:
    """The data a model is fitted again on: every epoch, without the stations alarmed
    there (``alarmed[k]`` for ``epochs[k]``); an epoch left with no station is dropped."""
    out = []
    for sset, gone in zip(epochs, alarmed, strict=True):
        keep = tuple(s for s in sset.ids if s not in gone)
        if keep:
            out.append(sset if len(keep) == len(sset) else sset.subset(keep))
    return out


def refit_model(
    epochs: Sequence[StationSet],
    alarmed: Sequence[Collection[str]],
    model: ReferenceModelName,
    *,
    noise: NoiseModel = DEFAULT_NOISE,
) -> ReferenceModel:
    """A re-estimation: the model fitted on ``epochs`` (all the data so far, ECEF m, m^2),
    each without the stations held in alarm there (``alarmed[k]`` for ``epochs[k]``)."""
    return fit_reference(refit_training(epochs, alarmed), model, noise=noise)


@dataclass(frozen=True)
class Reanalysis:
    """Every epoch of a network analysed against the model in use at it
    (:func:`reanalyze`)."""

    analyses: tuple[EpochAnalysis, ...]
    """One per epoch, in their order."""
    model: ReferenceModel
    """The model in use after the last epoch."""
    fitted_index: int
    """Index of the first epoch that model applies to."""


def reanalyze(
    keys: Sequence[str],
    epochs: Sequence[float],
    read: Callable[[str], StationSet],
    *,
    window: TrainingWindow,
    model: ReferenceModelName,
    thresholds: Thresholds,
    persistence: Persistence,
    options: AnalysisOptions,
    noise: NoiseModel = DEFAULT_NOISE,
    refit_every_days: float | None = None,
    scheduler: str | None = None,
) -> Reanalysis:
    """Fit a network's model on its training window and analyse every epoch against the
    model in use at it (with re-estimation, the model of :func:`refit_starts`, each fitted
    on the epochs before its start without their alarms).

    Parameters
    ----------
    keys : sequence of str
        The epochs, as ``read`` knows them, in epoch order.
    epochs : sequence of float
        Their epochs (decimal years), increasing; at least one after the window.
    read : callable
        ``read(key)`` gives the epoch's stations (ECEF m, m^2), as for
        :func:`geodesy.reprocess.analyze_epochs` (picklable for a Dask ``scheduler``).
    window, model, noise : the network's reference (:func:`geodesy.monitoring.fit_reference`)
    thresholds, persistence : the levels and their persistence, which decide the alarms
    options : AnalysisOptions
    refit_every_days : float, optional
        Re-estimation period (days); None fits once.
    scheduler : str, optional
        Dask scheduler of the analyses (one call per model).
    """
    after = [k for k, t in enumerate(epochs) if t > window.end]
    if not after:
        raise InputShapeError("reanalyze: no epoch after the training window to fit at.")
    starts = [after[i] for i in refit_starts([epochs[k] for k in after], refit_every_days)]
    ends = [*starts[1:], len(keys)]
    data = [read(k) for k, t in zip(keys, epochs, strict=True) if window.contains(t)]
    fitted = fit_reference(data, model, noise=noise)
    analyses: list[EpochAnalysis] = []
    for end in ends:
        done = len(analyses)
        if done:  # fitted again on everything before, without what was held in alarm
            raw = [
                raw_states(a, thresholds, training=t <= window.end)
                for a, t in zip(analyses, epochs[:done], strict=True)
            ]
            alarmed = alarmed_stations(raw, persistence)
            fitted = refit_model([read(k) for k in keys[:done]], alarmed, model, noise=noise)
        analyses += analyze_epochs(fitted, list(keys[done:end]), read, options, scheduler=scheduler)
    return Reanalysis(tuple(analyses), fitted, starts[-1])


def raw_states(
    analysis: EpochAnalysis, thresholds: Thresholds, *, training: bool
) -> dict[str, State]:
    """Each station's raw state at an analysed epoch (none when its analysis failed;
    ``"training"`` for all of them in the training window)."""
    if analysis.result is None:
        return {}
    return {
        st.id: "training" if training else st.state
        for st in station_states(analysis.result, thresholds)
    }
