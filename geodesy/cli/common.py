"""What the commands share: exit codes, the reading and option flags, pairing of two
files, the progress bar and the error messages."""

from __future__ import annotations

import argparse
import sys
from functools import partial
from pathlib import Path

import numpy as np

from geodesy.exceptions import StationFileError
from geodesy.io import FORMATS, SINEX_CONSTRAINTS, read_stations
from geodesy.options import AnalysisOptions, EstimationOptions, OptionsT, option_fields
from geodesy.pairing import EpochPair, pair_epochs

EXIT_OK, EXIT_USAGE, EXIT_INPUT, EXIT_CONVERGENCE = 0, 2, 3, 4


PLUGIN_GROUP = "geodesy.commands"
"""Entry-point group of the commands other packages add: ``geodesy NAME ARGS...`` calls the
entry point ``NAME`` (a function ``(args: list[str]) -> int``, the exit code) with ARGS.
The service adds ``monitor``, so the library never imports the service."""


CONVENTIONS = (
    "Model: target = scale * R @ source + t, position-vector convention; ECEF metres, "
    "covariances m^2, rotations mas, scale change ppb. FROM is epoch 1, TO epoch 2; TO is "
    "moved into the frame of FROM when the files name different frames."
)


class _UndecidableError(Exception):
    pass


def _reading() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument(
        "--format", choices=FORMATS, help="file format (default: detected from the content)"
    )
    p.add_argument("--frame", help="reference frame of files that name none (e.g. ITRF2014)")
    p.add_argument(
        "--constraints",
        choices=SINEX_CONSTRAINTS,
        default="keep",
        help="SINEX: keep the a-priori datum constraints, or remove them (the solution "
        "of the data alone; for two solutions constrained differently) (default: %(default)s)",
    )
    p.add_argument("--include", help="comma-separated station ids to use (default: all common)")
    p.add_argument("--exclude", help="comma-separated station ids to leave out")
    return p


def _two_files() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(add_help=False, parents=[_reading()])
    p.add_argument(
        "source", metavar="FROM", help="station file of epoch 1 (SINEX, CSV, tenv3, txyz2, pos)"
    )
    p.add_argument("target", metavar="TO", help="station file of epoch 2")
    p.add_argument(
        "--epoch-from",
        help="epoch of FROM (decimal year or ISO date): record of a time "
        "series, segment of a SINEX site, SINEX velocity propagation",
    )
    p.add_argument("--epoch-to", help="epoch of TO, as --epoch-from")
    return p


def scheduler_flag(parser: argparse.ArgumentParser, tasks: str, default: str) -> None:
    """The ``--scheduler ADDRESS`` flag of a command whose ``tasks`` (e.g. "the epochs") can
    run on a ``dask.distributed`` cluster; ``default`` says where they run without it."""
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help=f"run {tasks} as tasks of this dask.distributed scheduler (tcp://host:8786; "
        f"pip install 'geodesy[dask]'); default: {default}. The results are the same.",
    )


def option_flags(cls: type, title: str, skip: type | None = None) -> argparse.ArgumentParser:
    """One flag per field of the options class ``cls`` (less those of ``skip``).

    Flags, choices, defaults and help all come from :mod:`geodesy.options`:
    ``--name-with-dashes``, booleans as ``--name``/``--no-name``.
    """
    p = argparse.ArgumentParser(add_help=False)
    group = p.add_argument_group(title)
    skipped = {f.name for f in option_fields(skip)} if skip else set()
    for f in option_fields(cls):
        if f.name in skipped:
            continue
        flag = "--" + f.name.replace("_", "-")
        help_text = f.doc.replace("%", "%%") + " (default: %(default)s)"
        if f.kind is bool:
            group.add_argument(
                flag, action=argparse.BooleanOptionalAction, default=f.default, help=help_text
            )
        elif f.choices is not None:
            group.add_argument(flag, choices=f.choices, default=f.default, help=help_text)
        elif f.kind is tuple:
            group.add_argument(
                flag, type=_vector3, metavar="X,Y,Z", default=f.default, help=help_text
            )
        else:
            group.add_argument(flag, type=f.kind, default=f.default, help=help_text)
    return p


def _vector3(text: str) -> tuple[float, ...]:
    """argparse type: three comma-separated numbers."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f"expected X,Y,Z (three numbers), got {text!r}")
    return values


def _options(args: argparse.Namespace, cls: type[OptionsT]) -> OptionsT:
    """The options of ``cls`` given on the command line."""
    return cls.from_mapping(vars(args))


_ESTIMATION = option_flags(EstimationOptions, "estimation options")


_ANALYSIS = option_flags(AnalysisOptions, "analysis options", skip=EstimationOptions)


def _ids(text: str | None) -> set[str] | None:
    return None if text is None else {s.strip() for s in text.split(",") if s.strip()}


def _pair(args: argparse.Namespace) -> EpochPair:
    read = partial(
        read_stations, format=args.format, frame=args.frame, constraints=args.constraints
    )
    src, tgt = read(args.source, epoch=args.epoch_from), read(args.target, epoch=args.epoch_to)
    pair = pair_epochs(src, tgt, frame=args.frame)
    return _select(pair, _ids(args.include), _ids(args.exclude))


def _select(pair: EpochPair, include: set[str] | None, exclude: set[str] | None) -> EpochPair:
    ids = tuple(
        i
        for i in pair.source.ids
        if (include is None or i in include) and i not in (exclude or set())
    )
    if ids == pair.source.ids:
        return pair
    unknown = sorted((include or set()) - set(pair.source.ids))
    if unknown:
        raise StationFileError(f"--include names stations not common to both files: {unknown}")
    return pair_epochs(pair.source.subset(ids), pair.target.subset(ids))


def _notes(pair: EpochPair) -> None:
    for note in (*pair.source.notes, *pair.target.notes, *pair.notes):
        print(f"geodesy: {note}", file=sys.stderr)
    for label, missing in (("FROM", pair.only_in_source), ("TO", pair.only_in_target)):
        if missing:
            print(
                f"geodesy: stations only in {label}, left out: {', '.join(missing)}",
                file=sys.stderr,
            )


def progress(total: int, label: str):
    """Progress over ``total`` epochs: a tqdm bar on a terminal, plain lines otherwise
    (``geodesy: LABEL k/total``, for logs)."""
    if sys.stderr.isatty():
        from tqdm import tqdm

        return tqdm(total=total, unit="epoch", file=sys.stderr, desc=label)

    class _Lines:
        def __init__(self) -> None:
            self.done = 0

        def update(self, n: int = 1) -> None:
            self.done += n
            print(f"geodesy: {label} {self.done}/{total}", file=sys.stderr, flush=True)

        def close(self) -> None:
            pass

    return _Lines()


def _positive(text: str) -> float:
    """argparse type: a positive finite number."""
    value = float(text)
    if not (value > 0 and np.isfinite(value)):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return value


def error_text(err: BaseException, path: str | Path | None = None) -> str:
    """An error as the command line says it (:func:`cli_message`); a file that cannot be
    opened as ``NAME: reason`` (not ``[Errno 2]``)."""
    if isinstance(err, OSError) and err.filename is not None:
        return cli_message(f"{err.filename}: {err.strerror or err}", None, path)
    return cli_message(str(err), getattr(err, "option", None), path)


def cli_message(text: str, option: str | None = None, path: str | Path | None = None) -> str:
    """``text`` with the flag of the ``option`` that resolves it (``--format``) and
    ``path`` in front unless the message names it already (by path or by name)."""
    if option:
        text = f"{text.rstrip('.')} ({'--' + option.replace('_', '-')})."
    if path is not None and not text.startswith((str(path), Path(path).name)):
        text = f"{path}: {text}"
    return text
