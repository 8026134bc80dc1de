"""The ``geodesy`` command line.

Commands: ``estimate`` (the similarity), ``analyze`` (deformation analysis),
``report`` (HTML/Markdown/text report), ``batch`` (many epochs against a reference),
``triangulate`` (3-D points from two calibrated images),
``serve`` (the REST service), ``demo`` (the report of the sample data), ``options``
(the options table), and the commands installed packages add (:data:`PLUGIN_GROUP`:
``monitor``, monitoring networks on the service's store, from ``app.cli``).

Exit codes: 0 success, 2 usage error, 3 invalid input file, 4 failed convergence or
an undecidable analysis. Messages go to stderr, results to stdout.

Seed 000: N. Yano, K. Kanatani, "Optimal planar scene triangulation", IPSJ SIG
Technical Report (CVIM).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from functools import partial
from importlib.metadata import EntryPoint, entry_points
from pathlib import Path

import numpy as np

from geodesy._words import counted
from geodesy.allocator import keep_freed_memory
from geodesy.exceptions import ConvergenceError, GeodesyError, OptionError, StationFileError
from geodesy.io import FORMATS, SINEX_CONSTRAINTS, read_stations
from geodesy.options import (
    AnalysisOptions,
    EstimationOptions,
    OptionsT,
    option_fields,
    options_table,
)
from geodesy.pairing import EpochPair, pair_epochs
from geodesy.report import format_deformation_report, format_similarity_report
from geodesy.report.serialize import deformation_fields, similarity_fields
from geodesy.reprocess import reprocess, write_estimates_csv
from geodesy.samples import sample_path
from geodesy.stations import StationSet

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


def _parser(plugins: dict[str, EntryPoint]) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="geodesy", description="Geodetic deformation analysis. " + CONVENTIONS
    )
    sub = parser.add_subparsers(dest="command", required=True)
    est = sub.add_parser(
        "estimate",
        parents=[_two_files(), _ESTIMATION],
        help="the similarity between two station files",
        description=CONVENTIONS,
    )
    est.add_argument("--json", action="store_true", help="JSON with the field names of the service")
    ana = sub.add_parser(
        "analyze",
        parents=[_two_files(), _ESTIMATION, _ANALYSIS],
        help="which stations moved (HELMR1-style text)",
        description=CONVENTIONS,
    )
    ana.add_argument(
        "--json", action="store_true", help="JSON: the result of the service's POST /v1/analyses"
    )
    rep = sub.add_parser(
        "report",
        parents=[_two_files(), _ESTIMATION, _ANALYSIS],
        help="a report: HTML with figures, Markdown or text",
        description=CONVENTIONS,
    )
    rep.add_argument("-o", "--output", help="report.html or report.md (default: text on stdout)")
    rep.add_argument(
        "--format-report",
        dest="report_format",
        choices=("html", "markdown", "text"),
        help="default: from the output suffix",
    )
    bat = sub.add_parser(
        "batch",
        parents=[_reading(), _ESTIMATION],
        help="many epochs against a reference: a time series of transformations",
        description="Estimate the similarity of every FILE against REFERENCE. " + CONVENTIONS,
    )
    bat.add_argument("reference", metavar="REFERENCE", help="station file of the reference epoch")
    bat.add_argument("files", metavar="FILES", nargs="+", help="station files of the other epochs")
    bat.add_argument(
        "-o", "--output", required=True, help="results CSV (parameters and sigmas per epoch)"
    )
    bat.add_argument("--plot", help="PNG of the parameters against epoch with sigma bands")
    bat.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the epochs as tasks of this dask.distributed scheduler (tcp://host:8786; "
        "pip install 'geodesy[dask]'); default: in this process. The results are the same.",
    )
    tri = sub.add_parser(
        "triangulate",
        help="3-D points with covariances from two calibrated images",
        description=(
            "Optimal two-view triangulation (seed 000). CORRESPONDENCES: CSV with columns "
            "id,x1_px,y1_px,x2_px,y2_px (pixels from the principal point). CAMERAS: JSON "
            '{"camera1": {"rotation": 3x3, "centre": [x, y, z], "focal_px": f}, "camera2": ...} '
            "(rotation: camera axes as columns in world coordinates; centre in world units). "
            "Writes a station CSV (world units, covariances squared) that estimate/analyze read."
        ),
    )
    tri.add_argument("correspondences", metavar="CORRESPONDENCES")
    tri.add_argument("cameras", metavar="CAMERAS")
    tri.add_argument("-o", "--output", required=True, help="station CSV of the 3-D points")
    plane = tri.add_mutually_exclusive_group()
    plane.add_argument(
        "--plane", help="known plane --plane=nx,ny,nz,d (world units): planar triangulation"
    )
    plane.add_argument(
        "--estimate-plane", action="store_true", help="estimate the homography, triangulate on it"
    )
    tri.add_argument(
        "--sigma-px", type=_positive, default=1.0, help="image noise per coordinate (pixels)"
    )
    tri.add_argument(
        "--plane-sigma",
        type=_positive,
        help=(
            "uncertainty of the plane along its normal (world units), added to the planar "
            "points' covariances, which otherwise have rank 2 and cannot feed estimate"
        ),
    )
    srv = sub.add_parser("serve", help="start the REST service (uvicorn)")
    srv.add_argument("--host", default="127.0.0.1", help="bind address (default 127.0.0.1)")
    srv.add_argument("--port", type=int, default=8000)
    sub.add_parser(
        "options",
        help="every estimation and analysis option with its default, flag and JSON field",
    )
    demo = sub.add_parser("demo", help="write the HTML report of the Istanbul sample data")
    demo.add_argument(
        "-o", "--output", default="geodesy-demo-report.html", help="where to write it"
    )
    for name, ep in sorted(plugins.items()):  # listed here; main() hands them their arguments
        sub.add_parser(name, help=f"commands of {ep.module} (geodesy {name} --help)")
    return parser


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


def _cmd_estimate(args: argparse.Namespace) -> int:
    pair = _pair(args)
    result = pair.estimate(_options(args, EstimationOptions))
    _notes(pair)
    if args.json:
        fields = similarity_fields(result)
        fields["stations"] = [
            {"id": i, "residual_ecef_m": r.tolist()}
            for i, r in zip(pair.source.ids, result.residuals, strict=True)
        ]
        json.dump(fields, sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(
            format_similarity_report(
                result, pair.source.ids, title=f"Similarity {args.source} -> {args.target}"
            )
        )
    return EXIT_OK


def _cmd_analyze(args: argparse.Namespace) -> int:
    pair = _pair(args)
    result = pair.analyze(_options(args, AnalysisOptions))
    _notes(pair)
    if args.json:
        json.dump(deformation_fields(result, pair.source.xyz), sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(
            format_deformation_report(result, title=f"Deformation {args.source} -> {args.target}")
        )
    if not result.decided:
        raise _UndecidableError("the analysis is undecidable (see HISTORY); exit code 4")
    return EXIT_OK


def _write_report(
    pair: EpochPair,
    options: AnalysisOptions,
    output: str | None,
    fmt: str | None,
    names: tuple[str, str],
) -> int:
    from geodesy.report.document import build_report, render_html, render_markdown, render_text

    content = build_report(pair, options, source_name=names[0], target_name=names[1])
    fmt = fmt or (
        "html"
        if output and output.endswith((".html", ".htm"))
        else "markdown"
        if output and output.endswith(".md")
        else "text"
    )
    text = {"html": render_html, "markdown": render_markdown, "text": render_text}[fmt](content)
    if output:
        Path(output).write_text(text, encoding="utf-8")
        print(f"geodesy: {fmt} report written to {Path(output).resolve()}", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return EXIT_OK


def _cmd_report(args: argparse.Namespace) -> int:
    pair = _pair(args)
    _notes(pair)
    return _write_report(
        pair,
        _options(args, AnalysisOptions),
        args.output,
        args.report_format,
        (args.source, args.target),
    )


def _cmd_demo(args: argparse.Namespace) -> int:
    with sample_path("istanbul_1997-10.csv") as a, sample_path("istanbul_1998-03.csv") as b:
        pair = pair_epochs(read_stations(a), read_stations(b))
    names = ("Istanbul 1997-10", "Istanbul 1998-03")
    _write_report(pair, AnalysisOptions(), args.output, "html", names)
    print(Path(args.output).resolve())
    return EXIT_OK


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


def _cmd_batch(args: argparse.Namespace) -> int:
    read = partial(
        read_stations, format=args.format, frame=args.frame, constraints=args.constraints
    )
    reference = read(args.reference)
    options = _options(args, EstimationOptions)
    bar = progress(len(args.files), "batch")
    try:
        estimates = reprocess(
            reference,
            args.files,
            read,
            options,
            select=partial(_select, include=_ids(args.include), exclude=_ids(args.exclude)),
            scheduler=args.scheduler,
            progress=bar.update,
        )
    finally:
        bar.close()
    epochs, params, sigmas = [], [], []
    for e in estimates:
        if e.error is not None:
            print(f"geodesy: {e.key}: {e.error}", file=sys.stderr)
        elif e.epoch is not None and e.parameters is not None and e.sigmas is not None:
            epochs.append(e.epoch)
            params.append(e.parameters)
            sigmas.append(e.sigmas)
    with open(args.output, "w", newline="") as fh:
        count = write_estimates_csv(fh, estimates)
    written = counted(count, "epoch")
    print(f"geodesy: {written} written to {Path(args.output).resolve()}", file=sys.stderr)
    if args.plot and epochs:
        from geodesy.report import figures

        Path(args.plot).write_bytes(
            figures.time_series(np.array(epochs), np.array(params), np.array(sigmas))
        )
        print(f"geodesy: plot written to {Path(args.plot).resolve()}", file=sys.stderr)
    return EXIT_OK


def _positive(text: str) -> float:
    """argparse type: a positive finite number."""
    value = float(text)
    if not (value > 0 and np.isfinite(value)):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return value


def _cmd_triangulate(args: argparse.Namespace) -> int:
    import pandas as pd

    from geodesy.io import write_station_csv
    from geodesy.photogrammetry import Camera, triangulate_points

    try:
        table = pd.read_csv(args.correspondences)
        cams = json.loads(Path(args.cameras).read_text())
        cameras = [
            Camera(
                np.array(cams[k]["rotation"]),
                np.array(cams[k]["centre"]),
                float(cams[k]["focal_px"]),
            )
            for k in ("camera1", "camera2")
        ]
        p1 = table[["x1_px", "y1_px"]].to_numpy(dtype=float)
        p2 = table[["x2_px", "y2_px"]].to_numpy(dtype=float)
    except (KeyError, ValueError, TypeError, json.JSONDecodeError, pd.errors.ParserError) as err:
        raise StationFileError(f"{args.correspondences} / {args.cameras}: {err}") from None
    if args.plane_sigma is not None and not (args.plane or args.estimate_plane):
        print("geodesy: --plane-sigma needs --plane or --estimate-plane", file=sys.stderr)
        return EXIT_USAGE
    plane = None
    if args.plane:
        nx, ny, nz, d = (float(v) for v in args.plane.split(","))
        plane = (np.array([nx, ny, nz]), d)
    out = triangulate_points(
        p1,
        p2,
        *cameras,
        plane=plane,
        estimate_plane=args.estimate_plane,
        sigma_px=args.sigma_px,
        plane_sigma=args.plane_sigma,
    )
    t = out.triangulation
    ids = tuple(str(i) for i in table["id"])
    write_station_csv(
        StationSet(ids, t.points, t.points_covariance, np.full(len(ids), np.nan)), args.output
    )
    print(
        f"geodesy: {len(ids)} points ({out.mode}), RMS reprojection "
        f"{t.rms_reprojection_px:.4f} px, "
        f"written to {Path(args.output).resolve()}",
        file=sys.stderr,
    )
    return EXIT_OK


def _cmd_serve(args: argparse.Namespace) -> int:
    import uvicorn

    uvicorn.run("app.main:create_app", factory=True, host=args.host, port=args.port)
    return EXIT_OK


def _cmd_options(args: argparse.Namespace) -> int:
    sys.stdout.write(options_table())
    return EXIT_OK


COMMANDS = {
    "estimate": _cmd_estimate,
    "analyze": _cmd_analyze,
    "report": _cmd_report,
    "batch": _cmd_batch,
    "triangulate": _cmd_triangulate,
    "serve": _cmd_serve,
    "demo": _cmd_demo,
    "options": _cmd_options,
}


def _plugins() -> dict[str, EntryPoint]:
    """Commands other installed packages add (entry-point group :data:`PLUGIN_GROUP`)."""
    return {ep.name: ep for ep in entry_points(group=PLUGIN_GROUP)}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    keep_freed_memory()
    plugins = _plugins()
    try:
        if argv and argv[0] in plugins:
            return int(plugins[argv[0]].load()(argv[1:]))
        args = _parser(plugins).parse_args(argv)
        return COMMANDS[args.command](args)
    except OptionError as err:
        print(f"geodesy: {error_text(err)}", file=sys.stderr)
        return EXIT_USAGE
    except StationFileError as err:
        print(f"geodesy: invalid input file: {error_text(err)}", file=sys.stderr)
        return EXIT_INPUT
    except (ConvergenceError, _UndecidableError) as err:
        print(f"geodesy: {error_text(err)}", file=sys.stderr)
        return EXIT_CONVERGENCE
    except (GeodesyError, OSError) as err:
        print(f"geodesy: {error_text(err)}", file=sys.stderr)
        return EXIT_INPUT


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


if __name__ == "__main__":
    raise SystemExit(main())
