"""``geodesy monitor``: monitoring networks from the command line, on the service's store.

The commands use the service layer (:class:`app.services.networks.NetworkService`) on the
same data directory and database as the service (``GEODESY_DATA_DIR``,
``GEODESY_DATABASE_URL``, or ``--data-dir`` / ``--database-url``), so a network created
here is the one the dashboard shows, and the other way round. The package registers
this module's :func:`monitor` under the ``geodesy`` command (entry-point group
``geodesy.commands``). Webhook deliveries of the alerts an ingest raises are queued in
the database; the service's workers send them.

Exit codes as for ``geodesy``: 0 success, 2 usage (no such network, a name taken),
3 invalid input (every file is still tried; the bad ones are listed), 4 an analysis
that did not converge.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from functools import partial
from pathlib import Path
from typing import BinaryIO

from pydantic import ValidationError

from app.config import Settings
from app.db import Database
from app.schemas import (
    LevelsIn,
    NetworkIn,
    PersistenceIn,
    ReferenceIn,
    StatusOut,
    ThresholdsIn,
    TrainingIn,
)
from app.services.datasets import DatasetStore
from app.services.errors import (
    BusyError,
    ConflictError,
    InvalidFileError,
    InvalidRequestError,
    LibraryError,
    NotFoundError,
    QueueFullError,
    ServiceError,
)
from app.services.jobs import JobRunner
from app.services.networks import NetworkService
from geodesy._words import counted
from geodesy.cli import (
    EXIT_CONVERGENCE,
    EXIT_INPUT,
    EXIT_OK,
    EXIT_USAGE,
    cli_message,
    error_text,
    option_flags,
    progress,
)
from geodesy.exceptions import ConvergenceError, GeodesyError, OptionError
from geodesy.io import FORMATS, read_stations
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
from geodesy.report.monitoring import render_monitoring_html
from geodesy.timeseries import NOISE_MODELS, SERIES_FORMATS

DEFAULT_WARNING_MM = (
    DEFAULT_THRESHOLDS.horizontal_warning_mm,
    DEFAULT_THRESHOLDS.vertical_warning_mm,
)
DEFAULT_ALARM_MM = (DEFAULT_THRESHOLDS.horizontal_alarm_mm, DEFAULT_THRESHOLDS.vertical_alarm_mm)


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
    ingest.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="dask.distributed scheduler (tcp://host:8786) that runs the analyses "
        "(default: GEODESY_DASK_SCHEDULER; unset: in this process)",
    )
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
    imp.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="dask.distributed scheduler that runs the analyses (default: GEODESY_DASK_SCHEDULER)",
    )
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


def _service(args: argparse.Namespace) -> tuple[NetworkService, DatasetStore]:
    overrides = {
        k: v for k, v in (("data_dir", args.data_dir), ("database_url", args.database_url)) if v
    }
    settings = Settings(**overrides)
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    db = Database(settings.resolved_database_url)
    db.upgrade()
    store = DatasetStore(
        db, settings.data_dir, stale_s=settings.stale_upload_s, max_stations=settings.max_stations
    )
    jobs = JobRunner(db, settings, store)  # notify() only queues; the service delivers
    networks = NetworkService(
        db, store, settings.max_stations, notify=jobs.notify, webhook_allow=settings.webhook_allow
    )
    return networks, store


def _add_file(
    store: DatasetStore, path: str, fmt: str | None, network_id: str | None = None
) -> str:
    with open(path, "rb") as fh:
        upload: BinaryIO = fh
        name = Path(path).name
        return store.add([(name, upload)], name=name, format=fmt, network_id=network_id).id


def _cmd_init(args: argparse.Namespace) -> int:
    networks, store = _service(args)
    if any(n.name == args.name for n in networks.all()):
        raise ConflictError(f"a network named {args.name!r} exists")
    options = AnalysisOptions.from_mapping(vars(args))
    (hw, vw), (ha, va) = args.warning_mm, args.alarm_mm
    model = args.reference_model
    _check_reference_flags(args)
    window = args.training
    try:
        request = NetworkIn(
            name=args.name,
            options=options.as_dict(),
            thresholds=ThresholdsIn(
                horizontal_mm=LevelsIn(warning=hw, alarm=ha),
                vertical_mm=LevelsIn(warning=vw, alarm=va),
            ),
            reference=None
            if model in ("epoch", "velocities")  # set below from the file, if any
            else ReferenceIn(
                model=model,
                training=TrainingIn(start=repr(window.start), end=repr(window.end)),
                noise=args.noise,
                refit_every_days=args.refit_every_days,
            ),
            persistence=PersistenceIn(epochs=args.persistence.epochs, of=args.persistence.of),
            webhook_url=args.webhook_url,
        )
    except ValidationError as err:  # a flag out of its range
        first = err.errors()[0]
        where = ".".join(str(x) for x in first["loc"])
        raise InvalidRequestError(f"{where}: {first['msg']}") from None
    given = args.velocities or args.reference
    if given:
        try:
            dataset = _add_file(store, given, None)
        except OSError as err:
            raise InvalidFileError(f"{given}: {err}") from None
        request.reference = ReferenceIn(
            model=model, dataset=dataset, epoch=None if args.velocities else args.reference_epoch
        )
        try:
            net = networks.create(request)
        except BaseException:
            store.delete(dataset)  # a reference that cannot be read leaves nothing behind
            raise
    else:
        net = networks.create(request)
    if net.reference.model == "velocities":
        where = f"the positions and velocities of {given}, at each epoch"
    elif net.reference.model != "epoch":
        where = (
            f"{net.reference.model} of each station, fitted on {window.start:.4f}-"
            f"{window.end:.4f} when the first epoch after it arrives"
        )
        if net.reference.refit_every_days is not None:
            where += f", then again every {net.reference.refit_every_days:g} days"
    elif net.reference_epoch is None:
        where = "the first epoch ingested"
    else:
        where = f"the epoch {net.reference_epoch:.5f}"
    persistence = f"{net.persistence.epochs} of {net.persistence.of} epochs"
    print(f"network {net.name!r} ({net.id}), reference: {where}; persistence {persistence}")
    if net.webhook_secret is not None:
        print(
            f"webhook secret {net.webhook_secret} (shown once: the receiver checks "
            "X-Geodesy-Signature with it)"
        )
    return EXIT_OK


def _check_reference_flags(args: argparse.Namespace) -> None:
    """The flags each reference model takes, or a usage error naming the one out of place."""
    model = args.reference_model
    fitted = model in ("mean", "trajectory")
    wrong = None
    if fitted != (args.training is not None):
        wrong = "needs --training START/END" if fitted else "takes no --training"
    elif not fitted and args.refit_every_days is not None:
        wrong = "takes no --refit-every-days"
    elif (model == "velocities") != (args.velocities is not None):
        wrong = "needs --velocities FILE" if model == "velocities" else "takes no --velocities"
    elif model != "epoch" and args.reference:
        wrong = "takes no --reference"
    if wrong is not None:
        raise InvalidRequestError(f"--reference-model {model} {wrong}")


def _cmd_ingest(args: argparse.Namespace) -> int:
    if args.epoch and len(args.files) > 1:
        raise InvalidRequestError("--epoch needs exactly one FILE")
    networks, store = _service(args)
    net = networks.by_name(args.name)
    failed = skipped = 0
    bar = progress(2 * len(args.files), "ingest")  # each file: analysed, then written
    try:
        outcomes = networks.ingest_many(
            net.id,
            [partial(_add_file, store, path, args.format, net.id) for path in args.files],
            args.epoch,
            scheduler=args.scheduler or Settings().dask_scheduler,
            progress=bar.update,
        )
    finally:
        bar.close()
    for path, out in zip(args.files, outcomes, strict=True):
        if isinstance(out, (OSError, GeodesyError)):
            failed += 1
            print(f"geodesy monitor: {error_text(out, path)}", file=sys.stderr)
        elif isinstance(out, ServiceError):
            if isinstance(out, ConflictError):  # a re-run over the same files skips what is there
                skipped += 1
                print(f"geodesy monitor: {path}: skipped: {out.detail}", file=sys.stderr)
            else:
                failed += 1
                said = cli_message(out.detail, out.extra.get("option"), path)
                print(f"geodesy monitor: {said}", file=sys.stderr)
        elif isinstance(out, Exception):
            raise out
        else:
            for a in out.alerts:
                print(
                    f"{out.epoch:.5f} {a.station}: {a.previous_state} -> {a.state}",
                    file=sys.stderr,
                )
    done = len(args.files) - failed - skipped
    print(
        f"geodesy monitor: {counted(done, 'epoch')} ingested, {skipped} already there, "
        f"{failed} failed",
        file=sys.stderr,
    )
    return EXIT_INPUT if failed else EXIT_OK


def _cmd_import(args: argparse.Namespace) -> int:
    networks, _ = _service(args)
    net = networks.by_name(args.name)
    positions = None
    if args.positions:
        try:
            positions = read_stations(args.positions)
        except (GeodesyError, OSError) as err:
            raise InvalidFileError(f"{args.positions}: {err}") from None
    bar = None

    def expect(total: int) -> None:
        nonlocal bar
        bar = progress(total, "import")

    try:
        out = networks.import_series(
            net.id,
            [(path, Path(path)) for path in args.files],
            args.format,
            positions=positions,
            align=args.align,
            scheduler=args.scheduler or Settings().dask_scheduler,
            expect=expect,
            progress=lambda n: bar.update(n) if bar is not None else None,
        )
    finally:
        if bar is not None:
            bar.close()
    for f in out.files:
        if f.error is not None:
            print(f"geodesy monitor: {f.error}", file=sys.stderr)
    for line in out.failed:
        print(f"geodesy monitor: {line}", file=sys.stderr)
    if args.json:
        print(out.model_dump_json(indent=2))
    bad = sum(f.error is not None for f in out.files)
    print(
        f"geodesy monitor: {len(out.files) - bad} of {counted(len(out.files), 'file')}, "
        f"{counted(out.epochs, 'epoch')}: {out.ingested} ingested, {out.skipped} already "
        f"there, {len(out.failed)} failed; {counted(out.alerts, 'alert')}",
        file=sys.stderr,
    )
    return EXIT_INPUT if bad or out.failed else EXIT_OK


def _cmd_alerts(args: argparse.Namespace) -> int:
    networks, _ = _service(args)
    net = networks.by_name(args.name)
    alerts = networks.alerts(net.id)
    if args.json:
        print(json.dumps([a.model_dump() for a in alerts], indent=2))
        return EXIT_OK
    for a in alerts:
        start = "" if a.run_start_epoch is None else f" (since {a.run_start_epoch:.5f})"
        print(f"{a.epoch:.5f} {a.station}: {a.previous_state} -> {a.state}{start}")
    return EXIT_OK


def _fmt(values: Sequence[float | None] | None, width: int = 7) -> str:
    if values is None or any(v is None for v in values):
        return " ".join("-".rjust(width) for _ in range(3))
    return " ".join(f"{v:{width}.1f}" for v in values if v is not None)


def format_status(name: str, status: StatusOut) -> str:
    """The status as a table for a terminal (mm, mm/yr)."""
    comps = "e n u" if status.axes != "xyz" else "x y z"
    c = comps.split()
    head = (
        f"{'station':<10} {'state':<8} {'epoch':>10} "
        + " ".join(f"{'d' + k + '_mm':>7}" for k in c)
        + " "
        + " ".join(f"{'s' + k + '_mm':>7}" for k in c)
        + f" {'p':>9} "
        + " ".join(f"{'v' + k + '_mm/yr':>10}" for k in c)
    )
    ref = "-" if status.reference_epoch is None else f"{status.reference_epoch:.5f}"
    latest = "-" if status.latest_epoch is None else f"{status.latest_epoch:.5f}"
    lines = [f"network {name}: reference epoch {ref}, latest epoch {latest}", head]
    for s in status.stations:
        epoch = "-" if s.epoch is None else f"{s.epoch:.4f}"
        p = "-" if s.p_value is None else f"{s.p_value:.3g}"
        lines.append(
            f"{s.id:<10} {s.state:<8} {epoch:>10} {_fmt(s.displacement_enu_mm)} "
            f"{_fmt(s.sigma_enu_mm)} {p:>9} {_fmt(s.velocity_enu_mm_per_yr, 10)}"
        )
    return "\n".join(lines) + "\n"


def _cmd_status(args: argparse.Namespace) -> int:
    networks, _ = _service(args)
    net = networks.by_name(args.name)
    status = networks.status(net.id)
    if args.json:
        print(status.model_dump_json(indent=2))
    else:
        sys.stdout.write(format_status(net.name, status))
    return EXIT_OK


def _cmd_report(args: argparse.Namespace) -> int:
    networks, _ = _service(args)
    net = networks.by_name(args.name)
    Path(args.output).write_text(render_monitoring_html(networks.report(net.id)))
    print(Path(args.output).resolve())
    return EXIT_OK


COMMANDS = {
    "init": _cmd_init,
    "ingest": _cmd_ingest,
    "import": _cmd_import,
    "alerts": _cmd_alerts,
    "status": _cmd_status,
    "report": _cmd_report,
}


def monitor(argv: Sequence[str]) -> int:
    """``geodesy monitor ARGS``: returns the exit code."""
    args = parser().parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except ServiceError as err:
        print(f"geodesy monitor: {err.detail}", file=sys.stderr)
        return exit_code(err)


def exit_code(err: ServiceError) -> int:
    """The exit code of a service's refusal: the one place the command line maps them
    (an iteration that did not converge, bad input, or a wrong name or state)."""
    if isinstance(err, LibraryError) and err.error_type == ConvergenceError.__name__:
        return EXIT_CONVERGENCE
    if isinstance(err, NotFoundError | ConflictError | BusyError | QueueFullError):
        return EXIT_USAGE
    return EXIT_INPUT
