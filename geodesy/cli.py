"""The ``geodesy`` command line.

Exit codes: 0 success, 2 usage error, 3 invalid input file, 4 failed convergence.
Messages go to stderr, results to stdout.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from geodesy.exceptions import ConvergenceError, GeodesyError, StationFileError
from geodesy.io import FORMATS, read_stations
from geodesy.report import format_similarity_report
from geodesy.similarity import METHODS, estimate_similarity
from geodesy.stations import pair_epochs

EXIT_OK, EXIT_USAGE, EXIT_INPUT, EXIT_CONVERGENCE = 0, 2, 3, 4


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="geodesy", description="Geodetic deformation analysis of two epochs."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    est = sub.add_parser(
        "estimate",
        help="7-parameter similarity between two station files",
        description=(
            "Estimate target = scale * R @ source + t (position-vector convention) from two "
            "station files (SINEX, CSV, NGL tenv3/txyz2, PBO pos; ECEF metres, covariances in "
            "m^2), matched by station id. FROM is epoch 1, TO is epoch 2; TO is moved into the "
            "frame of FROM when the files name different frames."
        ),
    )
    est.add_argument("source", metavar="FROM", help="station file of epoch 1")
    est.add_argument("target", metavar="TO", help="station file of epoch 2")
    est.add_argument("--format", choices=FORMATS, help="file format (default: detected)")
    est.add_argument(
        "--epoch-from",
        help="epoch of FROM (decimal year or ISO date): picks the record of a time series, "
        "the segment of a SINEX site, and propagates SINEX velocities",
    )
    est.add_argument("--epoch-to", help="epoch of TO, as --epoch-from")
    est.add_argument("--frame", help="frame of files that name none (e.g. ITRF2014)")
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
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code."""
    args = _parser().parse_args(argv)
    try:
        pair = pair_epochs(
            read_stations(args.source, format=args.format, epoch=args.epoch_from, frame=args.frame),
            read_stations(args.target, format=args.format, epoch=args.epoch_to, frame=args.frame),
            frame=args.frame,
        )
        result = estimate_similarity(
            pair.source.xyz,
            pair.target.xyz,
            pair.source.cov,
            pair.target.cov,
            method=args.method,
            initial=args.initial,
            conditioning=not args.no_conditioning,
            tol=args.tol,
            max_iter=args.max_iter,
            ids=pair.source.ids,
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
            print(
                f"geodesy: stations only in {label}, left out: {', '.join(missing)}",
                file=sys.stderr,
            )
    title = f"Similarity {args.source} -> {args.target}"
    sys.stdout.write(format_similarity_report(result, pair.source.ids, title=title))
    return EXIT_OK


if __name__ == "__main__":
    raise SystemExit(main())
