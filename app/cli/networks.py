"""``geodesy monitor init|ingest|import``: networks made and fed on the service's store."""

from __future__ import annotations

import argparse
import sys
from functools import partial
from pathlib import Path
from typing import BinaryIO

from pydantic import ValidationError

from app.config import Settings
from app.db import Database
from app.schemas import LevelsIn, NetworkIn, PersistenceIn, ReferenceIn, ThresholdsIn, TrainingIn
from app.services.datasets import DatasetStore
from app.services.errors import ConflictError, InvalidFileError, InvalidRequestError, ServiceError
from app.services.jobs import JobRunner
from app.services.networks import NetworkService
from geodesy._words import counted
from geodesy.cli import EXIT_INPUT, EXIT_OK, cli_message, error_text, progress
from geodesy.exceptions import GeodesyError
from geodesy.io import read_stations
from geodesy.options import AnalysisOptions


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
