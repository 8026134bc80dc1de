"""The flags of ``geodesy monitor`` and their parsing (levels in mm, windows, persistence)."""

from __future__ import annotations

import argparse
from pathlib import Path

from geodesy.cli import option_flags, scheduler_flag
from geodesy.exceptions import OptionError
from geodesy.io import FORMATS
from geodesy.monitoring import (
    ALIGN_RULES,
    DEFAULT_NOISE,
    DEFAULT_PERSISTENCE,
    DEFAULT_THRESHOLDS,
    REFERENCE_MODELS,
    Persistence,
    TrainingWindow,
)
from geodesy.options import AnalysisOptions
from geodesy.timeseries import NOISE_MODELS, SERIES_FORMATS

DEFAULT_WARNING_MM = (
    DEFAULT_THRESHOLDS.horizontal_warning_mm,
    DEFAULT_THRESHOLDS.vertical_warning_mm,
)


DEFAULT_ALARM_MM = (DEFAULT_THRESHOLDS.horizontal_alarm_mm, DEFAULT_THRESHOLDS.vertical_alarm_mm)


SCHEDULER_DEFAULT = "GEODESY_DASK_SCHEDULER, unset: in this process"
"""Where the analyses of ``ingest`` and ``import`` run without ``--scheduler``."""


def _levels(text: str) -> tuple[float, float]:
    """argparse type: ``H,V`` in mm, both positive."""
    try:
        h, v = (float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected H,V (two numbers, mm), got {text!r}") from None
    if not (h > 0 and v > 0):
        raise argparse.ArgumentTypeError(f"levels must be positive, got {text!r}")
    return h, v


def _training(text: str) -> TrainingWindow:
    """argparse type: ``START/END``."""
    try:
        return TrainingWindow.parse(text)
    except (OptionError, ValueError) as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _persistence(text: str) -> Persistence:
    """argparse type: ``K/M``."""
    try:
        return Persistence.parse(text)
    except OptionError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def parser() -> argparse.ArgumentParser:
    store = argparse.ArgumentParser(add_help=False)
    group = store.add_argument_group("store (default: the service's settings)")
    group.add_argument("--data-dir", type=Path, help="GEODESY_DATA_DIR (default: var)")
    group.add_argument(
        "--database-url", help="GEODESY_DATABASE_URL (default: SQLite geodesy.db in the data dir)"
    )
    p = argparse.ArgumentParser(
        prog="geodesy monitor",
        description="Monitoring networks: every epoch analysed against the reference epoch, "
        "each station's state, series and alerts, on the service's store.",
    )
    sub = p.add_subparsers(dest="command", required=True)
    init = sub.add_parser(
        "init",
        parents=[store, option_flags(AnalysisOptions, "analysis options of every epoch")],
        help="create a network",
    )
    init.add_argument("name", metavar="NAME")
    init.add_argument(
        "--reference-model",
        choices=REFERENCE_MODELS,
        default="epoch",
        help="what each epoch is analysed against: one reference epoch; each station's mean "
        "position, or its trajectory (velocity, seasons) fitted over --training and predicted; "
        "the positions and velocities of a file (--velocities) (default: %(default)s)",
    )
    init.add_argument(
        "--training",
        metavar="START/END",
        type=_training,
        help="training window of the mean and trajectory models (ISO dates or decimal years)",
    )
    init.add_argument(
        "--velocities",
        metavar="FILE",
        help="the positions and velocities of --reference-model velocities, propagated to "
        "each epoch: a SINEX with VELX/VELY/VELZ for every site, or a station velocity CSV "
        "(a station CSV with epoch and ve,vn,vu,se,sn,su_mm_per_yr: E, N, U, mm/yr)",
    )
    init.add_argument(
        "--refit-every-days",
        metavar="DAYS",
        type=float,
        help="re-estimation of the mean and trajectory models: fitted again every DAYS on "
        "all the data so far except what was held in alarm (a slow creep not yet in alarm "
        "is learnt as motion; default: fitted once, on --training)",
    )
    init.add_argument(
        "--noise",
        choices=NOISE_MODELS,
        default=DEFAULT_NOISE,
        help="noise model of the trajectories (default: %(default)s)",
    )
    init.add_argument(
        "--reference", metavar="FILE", help="reference epoch (default: the first ingested)"
    )
    init.add_argument("--reference-epoch", help="epoch of FILE if it gives none, or its record")
    init.add_argument(
        "--persistence",
        metavar="K/M",
        type=_persistence,
        default=DEFAULT_PERSISTENCE,
        help="a station changes state when K of its last M epochs say so (hysteresis); 1/1: "
        "each epoch decides (a campaign of a few epochs) (default: "
        f"{DEFAULT_PERSISTENCE.epochs}/{DEFAULT_PERSISTENCE.of})",
    )
    init.add_argument(
        "--warning-mm",
        type=_levels,
        default=DEFAULT_WARNING_MM,
        metavar="H,V",
        help="warning levels, horizontal and vertical (mm; default: %(default)s)",
    )
    init.add_argument(
        "--alarm-mm",
        type=_levels,
        default=DEFAULT_ALARM_MM,
        metavar="H,V",
        help="alarm levels (mm; default: %(default)s)",
    )
    init.add_argument("--webhook-url", help="alerts are POSTed here as JSON (by the service)")
    ingest = sub.add_parser(
        "ingest", parents=[store], help="ingest epoch files (one epoch each) and analyse them"
    )
    ingest.add_argument("name", metavar="NAME")
    ingest.add_argument("files", metavar="FILE", nargs="+")
    ingest.add_argument("--format", choices=FORMATS, help="default: detected from the content")
    ingest.add_argument("--epoch", help="epoch of a file that gives none (one FILE only)")
    scheduler_flag(ingest, "the analyses", SCHEDULER_DEFAULT)
    imp = sub.add_parser(
        "import",
        parents=[store],
        help="import station time series (one station a file) as network epochs, one backfill",
    )
    imp.add_argument("name", metavar="NAME")
    imp.add_argument("files", metavar="SERIES_FILE", nargs="+")
    imp.add_argument(
        "--format", choices=SERIES_FORMATS, help="series format (default: detected per file)"
    )
    imp.add_argument(
        "--positions",
        metavar="FILE",
        help="station positions for series of displacements only (a station file of any "
        "format; default: the network's reference epoch)",
    )
    imp.add_argument(
        "--align",
        choices=ALIGN_RULES,
        default="day",
        help="records to network epochs: one a UTC day (at noon), or records at the same "
        "time (default: %(default)s)",
    )
    scheduler_flag(imp, "the analyses", SCHEDULER_DEFAULT)
    imp.add_argument("--json", action="store_true", help="what the import did, as JSON")
    alerts = sub.add_parser("alerts", parents=[store], help="the network's alerts")
    alerts.add_argument("name", metavar="NAME")
    alerts.add_argument("--json", action="store_true", help="the document of GET .../alerts")
    status = sub.add_parser("status", parents=[store], help="the latest state of every station")
    status.add_argument("name", metavar="NAME")
    status.add_argument("--json", action="store_true", help="the service's status document")
    report = sub.add_parser(
        "report", parents=[store], help="an HTML report with every station's time series"
    )
    report.add_argument("name", metavar="NAME")
    report.add_argument("-o", "--output", required=True, help="report.html")
    return p
