"""A real network over years: the alerts against one epoch, a mean and each station's
trajectory, side by side.

Run: ``.venv/bin/python experiments/real_network.py [--persistence 3/5]``.

Twelve GNSS stations of the Puget Sound and the Olympic Peninsula (Washington, USA),
daily GAGE/PBO solutions in NAM08, 2011-01-01 to 2015-12-31
(``data/networks/cascadia/``, sources in ``data/README.md``), go through the command
line a user runs, on a fresh store: ``geodesy monitor init`` with levels horizontal
10/25 mm and vertical 30/60 mm, then ``geodesy monitor import`` of the twelve files,
once per reference model. ``mean`` and ``trajectory`` are trained on 2011-2012 (two
years); ``epoch`` takes the first day (all twelve stations) as the reference;
``trajectory-refit`` refits the trajectories once a year (``--refit-every-days``);
``velocities`` takes the station velocity CSV ``data/networks/cascadia_velocities.csv``
(MIDAS velocities of 2011-2012, made by ``experiments/cascadia_velocities.py``). Printed:
the alerts, how many of them reach warning or alarm, the stations that end in warning
or alarm, the time each run took.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import tempfile
import time
from collections import Counter
from pathlib import Path

from geodesy.cli import main

FILES = sorted((Path(__file__).resolve().parents[1] / "data/networks/cascadia").glob("*.csv"))
VELOCITIES = FILES[0].parents[1] / "cascadia_velocities.csv"
LEVELS = ["--warning-mm", "10,30", "--alarm-mm", "25,60"]
TRAINING = "2011-01-01/2012-12-31"
MODELS = {
    "epoch": [],
    "mean": ["--reference-model", "mean", "--training", TRAINING],
    "trajectory": ["--reference-model", "trajectory", "--training", TRAINING],
    "trajectory-refit": [
        *("--reference-model", "trajectory", "--training", TRAINING),
        *("--refit-every-days", "365.25"),
    ],
    "velocities": ["--reference-model", "velocities", "--velocities", str(VELOCITIES)],
}


def run(model: str, persistence: str, folder: Path) -> dict:
    store = ["--data-dir", str(folder / model)]
    init = ["monitor", "init", "cascadia", *MODELS[model], *LEVELS, "--persistence", persistence]
    quiet = contextlib.redirect_stdout(io.StringIO())
    with quiet, contextlib.redirect_stderr(io.StringIO()):
        assert main([*init, *store]) == 0
    started = time.perf_counter()
    with (
        contextlib.redirect_stdout(io.StringIO()) as out,
        contextlib.redirect_stderr(io.StringIO()),
    ):
        main(["monitor", "import", "cascadia", *map(str, FILES), "--json", *store])
    seconds = time.perf_counter() - started
    imported = json.loads(out.getvalue())
    with contextlib.redirect_stdout(io.StringIO()) as out:
        main(["monitor", "alerts", "cascadia", "--json", *store])
    alerts = json.loads(out.getvalue())
    with contextlib.redirect_stdout(io.StringIO()) as out:
        main(["monitor", "status", "cascadia", "--json", *store])
    status = json.loads(out.getvalue())
    final = {s["id"]: s["state"] for s in status["stations"]}
    return {
        "model": model,
        "epochs": imported["ingested"],
        "alerts": len(alerts),
        "to warning/alarm": sum(a["state"] in ("warning", "alarm") for a in alerts),
        "stations reaching warning/alarm": sorted(
            {a["station"] for a in alerts if a["state"] in ("warning", "alarm")}
        ),
        "final": dict(Counter(final.values())),
        "first alarms": [
            (a["station"], round(a["epoch"], 3))
            for a in alerts
            if a["state"] == "alarm" and a["previous_state"] != "alarm"
        ][:12],
        "seconds": round(seconds, 1),
        "velocities": {
            s["id"]: (s.get("velocity_enu_mm_per_yr"), s.get("velocity_model"))
            for s in status["stations"]
        },
    }


def main_() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--persistence", default="3/5")
    p.add_argument("--models", default=",".join(MODELS), help="comma-separated (default: all)")
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        rows = [run(m, args.persistence, Path(tmp)) for m in args.models.split(",")]
    print(f"{len(FILES)} stations, persistence {args.persistence}, levels {' '.join(LEVELS)}")
    print("| reference | epochs | alerts | to warning/alarm | stations reaching warning/alarm "
          "| final states | import s |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        final = ", ".join(f"{k} {v}" for k, v in sorted(r["final"].items()))
        reached = ", ".join(r["stations reaching warning/alarm"]) or "none"
        print(
            f"| {r['model']} | {r['epochs']} | {r['alerts']} | {r['to warning/alarm']} | "
            f"{reached} | {final} | {r['seconds']} |"
        )
    for r in rows:
        print(r["model"], "first alarms:", r["first alarms"])
    for r in rows:
        print(f"{r['model']} velocities (E, N, U mm/yr):")
        for sid, (v, how) in sorted(r["velocities"].items()):
            shown = "-" if v is None else " ".join(f"{x:6.2f}" for x in v)
            print(f"  {sid}: {shown}  ({how})")


if __name__ == "__main__":
    main_()
