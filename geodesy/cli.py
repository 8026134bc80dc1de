"""The ``geodesy`` command line.

Commands: ``estimate`` (the similarity) and ``analyze`` (deformation analysis).
Exit codes: 0 success, 2 usage error, 3 invalid input file, 4 failed convergence.
Messages go to stderr, results to stdout.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from geodesy.deformation import DETECTIONS, analyze_deformation
from geodesy.exceptions import ConvergenceError, GeodesyError, StationFileError
from geodesy.io import FORMATS, read_stations
from geodesy.report import format_deformation_report, format_similarity_report
from geodesy.similarity import METHODS, MODELS, estimate_similarity
from geodesy.stations import pair_epochs

EXIT_OK, EXIT_USAGE, EXIT_INPUT, EXIT_CONVERGENCE = 0, 2, 3, 4


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="geodesy", description="Geodetic deformation analysis of two epochs."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    est = sub.add_parser(
        "estimate",
        parents=[_files_parser()],
        help="7-parameter similarity between two station files",
        description=(
            "Estimate target = scale * R @ source + t (position-vector convention) from two "
            "station files (SINEX, CSV, NGL tenv3/txyz2, PBO pos; ECEF metres, covariances in "
            "m^2), matched by station id. FROM is epoch 1, TO is epoch 2; TO is moved into the "
            "frame of FROM when the files name different frames."
        ),
    )
    est.add_argument("--method", choices=METHODS, default="modified_gauss_helmert")
    est.add_argument(
        "--initial",
        choices=("isotropic", "identity"),
        default="isotropic",
        help="initial value of the iterations (default: isotropic closed form)",
    )
    est.add_argument(
        "--no-conditioning",
        action="store_true",
        help="work on raw coordinates, as in the seed's Table 3 (J noisy from the 8th digit)",
    )
    est.add_argument(
        "--tol", type=float, default=1e-12, help="relative change of J that ends the iteration"
    )
    est.add_argument("--max-iter", type=int, default=100, help="iteration cap")
    est.add_argument(
        "--model",
        choices=MODELS,
        default="similarity",
        help="parameters: similarity (7), rigid (6, scale 1), translation (3)",
    )
    ana = sub.add_parser(
        "analyze",
        parents=[_files_parser()],
        help="which stations moved: global test, stable set, per-station tests",
        description=(
            "Deformation analysis of two station files: global chi-square test, stable-point "
            "detection, per-station displacements in North/East/Up (mm) relative to the "
            "similarity of the stable set, with sigmas, test statistics and 95 % ellipses."
        ),
    )
    ana.add_argument("--alpha", type=float, default=0.05, help="significance level of every test")
    ana.add_argument("--detection", choices=DETECTIONS, default="exclusion")
    ana.add_argument("--method", choices=METHODS, default="modified_gauss_helmert")
    ana.add_argument("--model", choices=MODELS, default="similarity")
    ana.add_argument(
        "--relative-covariances",
        action="store_true",
        help="covariances known up to a factor: F tests instead of chi-square",
    )
    return parser


def _files_parser() -> argparse.ArgumentParser:
    """FROM/TO and the reading options shared by the commands."""
    files = argparse.ArgumentParser(add_help=False)
    files.add_argument("source", metavar="FROM", help="station file of epoch 1")
    files.add_argument("target", metavar="TO", help="station file of epoch 2")
    files.add_argument("--format", choices=FORMATS, help="file format (default: detected)")
    files.add_argument(
        "--epoch-from",
        help="epoch of FROM (decimal year or ISO date): picks the record of a time series, "
        "the segment of a SINEX site, and propagates SINEX velocities",
    )
    files.add_argument("--epoch-to", help="epoch of TO, as --epoch-from")
    files.add_argument("--frame", help="frame of files that name none (e.g. ITRF2014)")
    return files


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code."""
    args = _parser().parse_args(argv)
    try:
        pair = pair_epochs(
            read_stations(args.source, format=args.format, epoch=args.epoch_from, frame=args.frame),
            read_stations(args.target, format=args.format, epoch=args.epoch_to, frame=args.frame),
            frame=args.frame,
        )
        src, tgt = pair.source, pair.target
        if args.command == "estimate":
            result = estimate_similarity(
                src.xyz,
                tgt.xyz,
                src.cov,
                tgt.cov,
                method=args.method,
                model=args.model,
                initial=args.initial,
                conditioning=not args.no_conditioning,
                tol=args.tol,
                max_iter=args.max_iter,
                ids=src.ids,
            )
            text = format_similarity_report(
                result, src.ids, title=f"Similarity {args.source} -> {args.target}"
            )
        else:
            analysis = analyze_deformation(
                src.xyz,
                tgt.xyz,
                src.cov,
                tgt.cov,
                ids=src.ids,
                alpha=args.alpha,
                detection=args.detection,
                method=args.method,
                model=args.model,
                variance_known=not args.relative_covariances,
            )
            text = format_deformation_report(
                analysis, title=f"Deformation {args.source} -> {args.target}"
            )
    except StationFileError as err:
        print(f"geodesy: invalid input file: {err}", file=sys.stderr)
        return EXIT_INPUT
    except ConvergenceError as err:
        print(f"geodesy: {err}", file=sys.stderr)
        return EXIT_CONVERGENCE
    except GeodesyError as err:
        print(f"geodesy: {err}", file=sys.stderr)
        return EXIT_INPUT
    for note in (*pair.source.notes, *pair.target.notes, *pair.notes):
        print(f"geodesy: {note}", file=sys.stderr)
    for label, missing in (("FROM", pair.only_in_source), ("TO", pair.only_in_target)):
        if missing:
            left_out = ", ".join(missing)
            print(f"geodesy: stations only in {label}, left out: {left_out}", file=sys.stderr)
    sys.stdout.write(text)
    return EXIT_OK


if __name__ == "__main__":
    raise SystemExit(main())
