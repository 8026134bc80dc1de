"""``geodesy series``: a station's trajectory and velocities from its time-series file(s).

``geodesy series fit FILE`` prints the trajectory of one station (velocity with its
sigma under the chosen noise model, beside MIDAS and white noise; the noise
parameters; seasonal amplitudes; steps) or, with ``--json``, the same as a document;
``geodesy series plot FILE -o fig.png`` draws the series with its trajectory and the
residuals' power spectrum; ``geodesy series velocity FILES... -o velocities.csv``
writes one row per station.
Units: mm, mm/yr; components E, N, U in the local frame of each series.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from geodesy.cli.common import scheduler_flag
from geodesy.exceptions import GeodesyError
from geodesy.timeseries.document import trajectory_document
from geodesy.timeseries.midas import MidasVelocity, midas_velocity
from geodesy.timeseries.model import (
    NOISE_MODELS,
    SEASONAL_PERIODS_YR,
    TRAJECTORY_NOISE,
    Trajectory,
)
from geodesy.timeseries.readers import SERIES_FORMATS
from geodesy.timeseries.stepsearch import StepSearch
from geodesy.timeseries.trajectory import fit_trajectory
from geodesy.timeseries.velocities import SeriesOptions, fit_file, station_velocities

VELOCITY_COLUMNS = (
    "station", "method", "first_epoch", "last_epoch", "records",
    "ve_mm_per_yr", "vn_mm_per_yr", "vu_mm_per_yr",
    "sigma_ve_mm_per_yr", "sigma_vn_mm_per_yr", "sigma_vu_mm_per_yr",
    "interval95_ve_mm_per_yr", "interval95_vn_mm_per_yr", "interval95_vu_mm_per_yr",
)  # fmt: skip


def _floats(text: str) -> tuple[float, ...]:
    return tuple(float(v) for v in text.split(",") if v.strip())


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="geodesy series", description=__doc__.split("\n\n")[1])
    sub = p.add_subparsers(dest="command", required=True)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--format", choices=SERIES_FORMATS, help="default: from the content")
    common.add_argument(
        "--noise", choices=NOISE_MODELS, default=TRAJECTORY_NOISE, help="default: %(default)s"
    )
    common.add_argument(
        "--periods",
        type=_floats,
        default=SEASONAL_PERIODS_YR,
        help="periods of the seasonal terms, years, comma-separated (default: "
        + ",".join(f"{p:g}" for p in SEASONAL_PERIODS_YR)
        + ")",
    )
    common.add_argument(
        "--steps",
        default="",
        help="epochs of offsets: comma-separated ISO dates or decimal years, or a step list "
        "in NGL's steps.txt layout (each station's own steps are taken)",
    )
    common.add_argument(
        "--find-steps",
        action="store_true",
        help="search for undocumented steps too (penalised likelihood, BIC); best with "
        "--screen-outliers, as a lone outlier looks like a step and its return",
    )
    common.add_argument(
        "--screen-outliers",
        action="store_true",
        help="drop records whose residual lies beyond 3 interquartile ranges (noted)",
    )
    fit = sub.add_parser("fit", parents=[common], help="the trajectory of one station")
    fit.add_argument("file", metavar="FILE")
    fit.add_argument("--reference-epoch", help="epoch of the position (default: mid-series)")
    fit.add_argument("--json", action="store_true", help="the trajectory as a JSON document")
    plot = sub.add_parser(
        "plot", parents=[common], help="the series, its trajectory and the residual spectrum"
    )
    plot.add_argument("file", metavar="FILE")
    plot.add_argument("-o", "--output", required=True, help="PNG file")
    vel = sub.add_parser("velocity", parents=[common], help="velocities of many stations")
    vel.add_argument("files", metavar="FILES", nargs="+")
    vel.add_argument("-o", "--output", required=True, help="CSV, one row per station and method")
    scheduler_flag(vel, "the stations' fits", "in this process")
    return p


def _table(
    fit: Trajectory,
    white: Trajectory | None,
    midas: MidasVelocity | None,
    search: StepSearch | None = None,
) -> str:
    rows = [
        f"Trajectory of {fit.station}: {len(fit.epochs)} records, "
        f"{fit.epochs[0]:.4f}-{fit.epochs[-1]:.4f}, noise {fit.noise_model}",
        "",
        f"{'':<34}{'East':>16}{'North':>16}{'Up':>16}",
    ]

    def line(label: str, v: np.ndarray, s: np.ndarray) -> str:
        return f"{label:<34}" + "".join(f"{a:>9.2f} +-{b:>5.2f}" for a, b in zip(v, s, strict=True))

    rows.append(
        line(
            f"velocity [mm/yr] {fit.noise_model}",
            fit.velocity_mm_per_yr,
            fit.velocity_sigma_mm_per_yr,
        )
    )
    rows.append(
        f"{'95 % interval [mm/yr]':<34}"
        + "".join(f"{'+-':>11}{h:>5.2f}" for h in fit.velocity_interval95_mm_per_yr)
    )
    if white is not None:
        rows.append(
            line("velocity [mm/yr] white", white.velocity_mm_per_yr, white.velocity_sigma_mm_per_yr)
        )
    if midas is not None:
        rows.append(
            line("velocity [mm/yr] MIDAS", midas.velocity_mm_per_yr, midas.velocity_sigma_mm_per_yr)
        )
    comps = fit.components
    rows.append(
        f"{'spectral index':<34}"
        + "".join(f"{c.noise.kappa:>9.2f} +-{c.noise.kappa_sigma:>5.2f}" for c in comps)
    )
    rows.append(
        f"{'power-law ampl. [mm/yr^-k/4]':<34}"
        + "".join(f"{c.noise.powerlaw_amplitude:>16.2f}" for c in comps)
    )
    rows.append(f"{'white noise [mm]':<34}" + "".join(f"{c.noise.white_mm:>16.2f}" for c in comps))
    for P in fit.periods_yr:
        amp = [
            1e3
            * float(
                np.hypot(
                    *c.parameters[
                        [c.names.index(f"sin_{P:g}yr_m"), c.names.index(f"cos_{P:g}yr_m")]
                    ]
                )
            )
            for c in comps
        ]
        rows.append(f"{f'amplitude {P:g} yr [mm]':<34}" + "".join(f"{a:>16.2f}" for a in amp))
    for s in fit.steps:
        name = f"step_{s:.4f}_m"
        k = comps[0].names.index(name)
        v = np.array([c.parameters[k] for c in comps]) * 1e3
        sd = np.array([c.sigmas[k] for c in comps]) * 1e3
        rows.append(line(f"step {s:.4f} [mm]", v, sd))
    if search is not None:
        found = ", ".join(f"{st.epoch:.4f} ({st.statistic:.1f})" for st in search.steps)
        rows.append(
            f"steps found (statistic > BIC penalty {search.penalty:.1f}): {found or 'none'}"
        )
    rows.append(f"log-likelihood {fit.log_likelihood:.2f}, AIC {fit.aic:.2f}, BIC {fit.bic:.2f}")
    return "\n".join(rows) + "\n"


def _options(args: argparse.Namespace) -> SeriesOptions:
    """``--steps`` naming a file is a step list, else comma-separated epochs."""
    is_list = bool(args.steps) and Path(args.steps).is_file()
    return SeriesOptions(
        format=args.format,
        noise=args.noise,
        periods_yr=tuple(args.periods),
        steps=() if is_list else tuple(s.strip() for s in args.steps.split(",") if s.strip()),
        step_list=args.steps if is_list else None,
        reference_epoch=getattr(args, "reference_epoch", None),
        screen_outliers=args.screen_outliers,
        find_steps=args.find_steps,
    )


def _cmd_fit(args: argparse.Namespace) -> int:
    s, fit, search = fit_file(args.file, _options(args))
    for note in s.notes:
        print(f"geodesy: {note}", file=sys.stderr)
    options = {
        "periods_yr": args.periods,
        "steps": fit.steps,
        "reference_epoch": fit.reference_epoch,
    }
    white = None if args.noise == "white" else fit_trajectory(s, noise="white", **options)
    try:
        midas = midas_velocity(s, steps=fit.steps)
    except GeodesyError as err:
        print(f"geodesy: MIDAS not computed: {err}", file=sys.stderr)
        midas = None
    if args.json:
        json.dump(trajectory_document(fit, midas, search), sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(_table(fit, white, midas, search))
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from geodesy.report.figures import trajectory  # matplotlib only when drawing

    s, fit, _ = fit_file(args.file, _options(args))
    with open(args.output, "wb") as fh:
        fh.write(trajectory(s, fit))
    print(f"geodesy: figure written to {args.output}", file=sys.stderr)
    return 0


def _cmd_velocity(args: argparse.Namespace) -> int:
    from geodesy.cli import progress  # the bar of geodesy batch

    bar = progress(len(args.files), "series velocity")
    try:
        rows = station_velocities(
            args.files, _options(args), scheduler=args.scheduler, progress=bar.update
        )
    finally:
        bar.close()
    failed = [r for r in rows if r.error is not None]
    for r in failed:
        print(f"geodesy: {r.path}: {r.error}", file=sys.stderr)
    with open(args.output, "w", newline="") as fh:
        out = csv.writer(fh)
        out.writerow(VELOCITY_COLUMNS)
        for r in rows:
            if r.error is None:
                out.writerow(
                    [
                        r.station,
                        r.method,
                        r.first_epoch,
                        r.last_epoch,
                        r.records,
                        *r.velocity_mm_per_yr,
                        *r.sigma_mm_per_yr,
                        *r.interval95_mm_per_yr,
                    ]
                )
    written = len(rows) - len(failed)
    print(f"geodesy: {written} rows written to {args.output}", file=sys.stderr)
    return 3 if failed else 0


def series(argv: Sequence[str]) -> int:
    """``geodesy series ...`` (registered as a command of the ``geodesy`` console script)."""
    args = parser().parse_args(list(argv))
    return {"fit": _cmd_fit, "plot": _cmd_plot, "velocity": _cmd_velocity}[args.command](args)
