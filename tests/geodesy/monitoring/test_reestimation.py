"""Re-estimation (reference.refit_every_days): which data a refit takes, the schedule,
and what it does on the synthetic moving network (a step still alarms, the slow creep
is learnt as motion)."""

from __future__ import annotations

import numpy as np
import pytest

from geodesy.monitoring import (
    DEFAULT_PERSISTENCE,
    Persistence,
    Thresholds,
    TrainingWindow,
    alarmed_stations,
    fit_reference,
    hold_states,
    reanalyze,
    refit_starts,
    refit_training,
    station_states,
)
from geodesy.options import AnalysisOptions
from geodesy.reprocess import analyze_epochs
from geodesy.samples import synthetic_moving_network

LEVELS = Thresholds(10.0, 15.0, 30.0, 45.0)
WINDOW = TrainingWindow.parse("2020-01-01/2021-12-31")


def test_alarmed_stations_are_those_hold_states_holds_in_alarm() -> None:
    rng = np.random.default_rng(3)
    states = ["ok", "warning", "alarm", "no_data"]
    raw = [
        {s: str(rng.choice(states, p=[0.5, 0.2, 0.25, 0.05])) for s in "ABC" if rng.random() < 0.8}
        for _ in range(60)
    ]
    p = Persistence(2, 4)
    got = alarmed_stations(raw, p)
    for station in "ABC":
        at = [k for k, r in enumerate(raw) if station in r]
        held = hold_states([raw[k][station] for k in at], p)  # type: ignore[misc]
        expected = {k for k, h in zip(at, held, strict=True) if h.state == "alarm"}
        assert {k for k, g in enumerate(got) if station in g} == expected
    assert any(got) and not all(got)


def test_refit_schedule_and_data() -> None:
    net = synthetic_moving_network(years=2.2)
    epochs = net.epochs[::30]
    assert refit_starts([e.epoch for e in epochs], None) == [0]
    starts = refit_starts([e.epoch for e in epochs], 200.0)
    gaps = np.diff([epochs[k].epoch for k in starts]) * 365.25
    assert len(starts) == 4 and np.all(gaps >= 200.0) and np.all(gaps < 230.0)
    alarmed = [{"S01", "S02"} if k % 2 else set() for k in range(len(epochs))]
    data = refit_training(epochs, alarmed)
    assert [len(d) for d in data] == [
        len(set(e.ids) - a) for e, a in zip(epochs, alarmed, strict=True)
    ]
    assert "S01" not in data[1].ids and "S01" in data[0].ids
    # an epoch whose every station was in alarm is not data at all
    assert len(refit_training(epochs[:2], [set(), set(epochs[1].ids)])) == 1


@pytest.fixture(scope="module")
def weekly():
    """Six years of the synthetic network, one epoch a week: S04 steps 20 mm at 2024.5,
    S09 creeps 12 mm/yr from 2023.5 (it crosses the 15 mm alarm level at 2024.75)."""
    return synthetic_moving_network().epochs[::7]


def _first_alarms(epochs, analyses) -> dict[str, float]:
    series: dict[str, list[tuple[float, str]]] = {}
    for e, a in zip(epochs, analyses, strict=True):
        assert a.result is not None, a.error
        if e.epoch > WINDOW.end:
            for st in station_states(a.result, LEVELS):
                series.setdefault(st.id, []).append((e.epoch, st.state))
    first = {}
    for sid, rows in series.items():
        held = hold_states([r for _, r in rows], DEFAULT_PERSISTENCE)
        alarms = [t for (t, _), h in zip(rows, held, strict=True) if h.state == "alarm"]
        if alarms:
            first[sid] = alarms[0]
    return first


def _reanalyze(weekly, every_days):
    keys = [str(k) for k in range(len(weekly))]
    return reanalyze(
        keys,
        [e.epoch for e in weekly],
        lambda k: weekly[int(k)],
        window=WINDOW,
        model="trajectory",
        noise="white",
        refit_every_days=every_days,
        thresholds=LEVELS,
        persistence=DEFAULT_PERSISTENCE,
        options=AnalysisOptions(),
    )


def test_without_refits_it_is_one_fit_and_one_backfill(weekly) -> None:
    done = _reanalyze(weekly, None)
    model = fit_reference(
        [e for e in weekly if WINDOW.contains(e.epoch)], "trajectory", noise="white"
    )
    keys = [str(k) for k in range(len(weekly))]
    alone = analyze_epochs(model, keys, lambda k: weekly[int(k)], AnalysisOptions())
    assert done.model.as_dict() == model.as_dict()
    assert weekly[done.fitted_index].epoch > WINDOW.end > weekly[done.fitted_index - 1].epoch
    for a, b in zip(done.analyses, alone, strict=True):
        assert a.result is not None and b.result is not None
        for x, y in zip(a.result.stations, b.result.stations, strict=True):
            np.testing.assert_array_equal(x.displacement_enu_m, y.displacement_enu_m)


def test_refits_learn_the_slow_creep_and_keep_the_step(weekly) -> None:
    """Once a year: S04's step (fast) is alarmed as without refits and its alarmed epochs
    stay out of the later fits; S09's creep, taken in by the refit at 2024.0 while it
    was below the levels, alarms later than without."""
    once = _first_alarms(weekly, _reanalyze(weekly, None).analyses)
    yearly = _reanalyze(weekly, 365.25)
    refitted = _first_alarms(weekly, yearly.analyses)
    assert set(once) == {"S04", "S09"}, once
    assert refitted["S04"] == once["S04"] and 2024.5 < once["S04"] < 2024.6
    # later by weeks at least (0.17 yr here: 2024.73 -> 2024.90)
    assert refitted.get("S09", np.inf) > once["S09"] + 0.06, (once, refitted)
    assert set(refitted) <= {"S04", "S09"}
    # the last model is the fourth (2022.0, then each first epoch a year or more after the
    # last fit, a week apart), and it did not learn the step: S04 stays alarmed
    assert 2025.0 <= weekly[yearly.fitted_index].epoch < 2025.1
    last = yearly.analyses[-1].result
    assert last is not None
    assert np.hypot(*1e3 * last.station("S04").displacement_enu_m[:2]) > 15.0
