"""Monitoring over years with the library's functions, as the service runs them
(fit_reference, analyze_epochs, station_states, hold_states):

* a synthetic network of 12 moving stations over 6 years of daily epochs, one stepping
  in year 5, one creeping off its trajectory from year 4: against each station's
  trajectory only those two alarm, when they should; against the first epoch, all do;
* the sample network (one reference epoch, alpha 0.001): persistence removes the
  flapping of the stable stations and still alarms the jump within k epochs.
"""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from geodesy.monitoring import (
    DEFAULT_PERSISTENCE,
    SEVERITY,
    Persistence,
    Thresholds,
    TrainingWindow,
    fit_reference,
    hold_states,
    station_states,
)
from geodesy.options import AnalysisOptions
from geodesy.reprocess import analyze_epochs
from geodesy.samples import synthetic_monitoring_epochs, synthetic_moving_network
from geodesy.stations import StationSet

LEVELS = Thresholds(10.0, 15.0, 30.0, 45.0)  # mm: horizontal 10/15, vertical 30/45
CREEP_LAG_YR = 0.25
"""The creep alarms within 3 months of its crossing the alarm level (3 mm of creep, about
one sigma of a station's deviation from its predicted trajectory four years out)."""


def _raw_states(reference, epochs: list[StationSet], options: AnalysisOptions, levels):
    """Each station's (epoch, raw state) in epoch order, from analyses as a backfill."""
    by_key = {str(k): e for k, e in enumerate(epochs)}
    analyses = analyze_epochs(reference, list(by_key), by_key.__getitem__, options)
    series: dict[str, list[tuple[float, str]]] = {}
    for a, e in zip(analyses, epochs, strict=True):
        assert a.result is not None, a.error
        for st in station_states(a.result, levels):
            series.setdefault(st.id, []).append((e.epoch, st.state))
    return series


def _held(series, persistence: Persistence):
    return {
        sid: [(t, h.state) for (t, _), h in zip(rows, hold_states([r for _, r in rows], persistence), strict=True)]
        for sid, rows in series.items()
    }  # fmt: skip


@pytest.fixture(scope="module")
def moving():
    net = synthetic_moving_network()
    window = TrainingWindow(2020.0, 2022.0)  # years 1-2
    training = [e for e in net.epochs if window.contains(e.epoch or 0.0)]
    later = [e for e in net.epochs if (e.epoch or 0.0) > window.end]
    model = fit_reference(training, "trajectory")  # flicker+white
    held = _held(_raw_states(model, later, AnalysisOptions(), LEVELS), DEFAULT_PERSISTENCE)
    return net, model, held


def test_against_its_trajectory_only_the_step_and_the_creep_alarm(moving) -> None:
    net, model, held = moving
    assert model.no_model == {} and len(model.ids) == 12
    reached = {sid for sid, rows in held.items() if any(SEVERITY.get(s, 0) >= 2 for _, s in rows)}
    assert reached == {net.step_station, net.creep_station}  # no warning anywhere else
    # the step: alarmed at its third epoch (persistence 3 of 5), never before it
    step = held[net.step_station]
    after = [k for k, (t, _) in enumerate(step) if t >= net.step_epoch]
    first_alarm = next(k for k, (_, s) in enumerate(step) if s == "alarm")
    assert first_alarm - after[0] == DEFAULT_PERSISTENCE.epochs - 1
    assert all(s == "alarm" for _, s in step[first_alarm:])
    # the creep: 12 mm/yr East from creep_start crosses the 15 mm alarm level 1.25 yr later
    creep = held[net.creep_station]
    crossing = net.creep_start + LEVELS.horizontal_alarm_mm / net.creep_enu_mm_per_yr[0]
    alarm_at = next(t for t, s in creep if s == "alarm")
    assert abs(alarm_at - crossing) < CREEP_LAG_YR, (alarm_at, crossing)
    assert next(t for t, s in creep if s != "ok") > net.creep_start


def test_the_trajectory_velocities_are_the_true_ones(moving) -> None:
    net, model, _ = moving
    for k, station in enumerate(model.stations):
        v, sigma = station.velocity_enu_mm_per_yr  # type: ignore[union-attr]
        z = (v - net.velocities_enu_mm_per_yr[k]) / sigma
        # 36 velocities: a largest |z| of 3 is usual, 4 would say the sigmas are too small
        assert np.all(np.abs(z) < 4), (station.station, v, net.velocities_enu_mm_per_yr[k])


def test_against_the_first_epoch_every_moving_station_alarms() -> None:
    """The same network against one reference epoch (today's model), every 10th day:
    the stations move tens of mm a year relative to each other, so every one of them
    alarms (the similarity takes out only the network's common motion)."""
    net = synthetic_moving_network()
    epochs = net.epochs[1::10]
    held = _held(_raw_states(net.epochs[0], epochs, AnalysisOptions(), LEVELS), DEFAULT_PERSISTENCE)
    alarmed = {sid for sid, rows in held.items() if any(s == "alarm" for _, s in rows)}
    assert len(alarmed) == 12, alarmed
    final = Counter(rows[-1][1] for rows in held.values())
    assert final["alarm"] >= 8, final  # and most stay there


def test_persistence_removes_the_sample_networks_flapping() -> None:
    epochs = synthetic_monitoring_epochs()  # S03 creeps from day 100, S07 jumps at day 200
    raw = _raw_states(
        epochs[0], epochs[1:], AnalysisOptions(alpha=0.001), Thresholds(10, 20, 30, 60)
    )
    changes = {}
    for p in (Persistence(1, 1), DEFAULT_PERSISTENCE):
        held = _held(raw, p)
        changes[p] = {
            sid: sum(a != b for (_, a), (_, b) in zip([(0, "ok"), *rows], rows, strict=False))
            for sid, rows in held.items()
        }
    one, kept = changes[Persistence(1, 1)], changes[DEFAULT_PERSISTENCE]
    assert one["S04"] >= 10 and one["S05"] >= 5  # each epoch alone: the stable ones flap
    stable = [s for s in kept if s not in ("S03", "S07")]
    assert all(kept[s] == 0 for s in stable), kept
    jump = _held(raw, DEFAULT_PERSISTENCE)["S07"]
    first = next(k for k, (_, s) in enumerate(jump) if s == "alarm")
    assert first + 1 == 200 + DEFAULT_PERSISTENCE.epochs - 1  # day 202: the jump's third epoch
