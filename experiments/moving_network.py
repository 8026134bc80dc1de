"""The synthetic moving network against one epoch and against each station's trajectory.

Run: ``.venv/bin/python experiments/moving_network.py``.

:func:`geodesy.samples.synthetic_moving_network`: 12 stations, 6 years of daily epochs
from 2020.0, velocities -30..+30 mm/yr, annual terms, flicker + white noise; ``S04``
steps 20 mm East and -12 mm North at 2024.5, ``S09`` creeps 12 mm/yr East from 2023.5
(crossing the 15 mm alarm level at 2024.75). Levels horizontal 10/15 mm, vertical
30/45 mm; persistence 3 of 5; the library's functions as the service runs them
(``tests/geodesy/monitoring/test_networks_over_years.py`` asserts the same). Printed per
reference: the alerts after the training window (2022.0 on), how many reach warning or
alarm, which stations, and each one's first alarm. The trajectory reference runs once as
fitted on the window and once per re-estimation period of ``REFIT_DAYS``
(:func:`geodesy.monitoring.reanalyze`, as the service's ``reference.refit_every_days``).
"""

from __future__ import annotations

import time

from geodesy.monitoring import (
    DEFAULT_PERSISTENCE,
    SEVERITY,
    Thresholds,
    TrainingWindow,
    fit_reference,
    hold_states,
    reanalyze,
    station_states,
)
from geodesy.options import AnalysisOptions
from geodesy.reprocess import analyze_epochs
from geodesy.samples import synthetic_moving_network

LEVELS = Thresholds(10.0, 15.0, 30.0, 45.0)
REFIT_DAYS = (365.25, 91.3)


def alerts(reference, epochs) -> list[tuple[str, float, str, str]]:
    keys = {str(k): e for k, e in enumerate(epochs)}
    return transitions(
        analyze_epochs(reference, list(keys), keys.__getitem__, AnalysisOptions()), epochs
    )


def transitions(analyses, epochs) -> list[tuple[str, float, str, str]]:
    """(station, epoch, from level, to level) of each change of held level."""
    series: dict[str, list[tuple[float, str]]] = {}
    for a, e in zip(analyses, epochs, strict=True):
        assert a.result is not None, a.error
        for st in station_states(a.result, LEVELS):
            series.setdefault(st.id, []).append((e.epoch or 0.0, st.state))
    out = []
    for sid, rows in series.items():
        level = "ok"
        for (t, _), h in zip(
            rows, hold_states([r for _, r in rows], DEFAULT_PERSISTENCE), strict=True
        ):
            if h.level != level:
                out.append((sid, t, level, h.level))
            level = h.level
    return sorted(out, key=lambda a: a[1])


def main() -> None:
    net = synthetic_moving_network()
    window = TrainingWindow(2020.0, 2022.0)
    training = [e for e in net.epochs if window.contains(e.epoch or 0.0)]
    later = [e for e in net.epochs if (e.epoch or 0.0) > window.end]
    started = time.perf_counter()
    model = fit_reference(training, "trajectory")
    fitted = time.perf_counter() - started
    runs = {"epoch (2020.0)": alerts(net.epochs[0], later), "trajectory": alerts(model, later)}
    print(f"trajectories of 12 stations fitted in {fitted:.1f} s; {len(later)} epochs after 2022.0")
    for days in REFIT_DAYS:
        started = time.perf_counter()
        keys = {str(k): e for k, e in enumerate(net.epochs)}
        done = reanalyze(
            list(keys),
            [e.epoch or 0.0 for e in net.epochs],
            keys.__getitem__,
            window=window,
            model="trajectory",
            thresholds=LEVELS,
            persistence=DEFAULT_PERSISTENCE,
            options=AnalysisOptions(),
            refit_every_days=days,
        )
        n = len(training)
        runs[f"trajectory, refit every {days:g} days"] = transitions(done.analyses[n:], later)
        print(f"refit every {days:g} days: {time.perf_counter() - started:.0f} s")
    print("| reference | alerts | to warning or alarm | stations reaching it | first alarms |")
    print("|---|---|---|---|---|")
    for name, found in runs.items():
        high = [a for a in found if SEVERITY[a[3]] >= 2]
        first: dict[str, float] = {}
        for sid, t, _, state in found:
            if state == "alarm":
                first.setdefault(sid, t)
        shown = ", ".join(f"{s} {t:.3f}" for s, t in sorted(first.items()))
        stations = sorted({a[0] for a in high})
        reached = f"{len(stations)}: {', '.join(stations)}"
        print(f"| {name} | {len(found)} | {len(high)} | {reached} | {shown} |")


if __name__ == "__main__":
    main()
