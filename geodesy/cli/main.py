"""The parser of every command, the commands installed packages add, and ``main``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from importlib.metadata import EntryPoint, entry_points

from geodesy.allocator import keep_freed_memory
from geodesy.cli.batch import _cmd_batch
from geodesy.cli.common import (
    _ANALYSIS,
    _ESTIMATION,
    CONVENTIONS,
    EXIT_CONVERGENCE,
    EXIT_INPUT,
    EXIT_OK,
    EXIT_USAGE,
    PLUGIN_GROUP,
    _positive,
    _reading,
    _two_files,
    _UndecidableError,
    error_text,
    scheduler_flag,
)
from geodesy.cli.pairs import _cmd_analyze, _cmd_demo, _cmd_estimate, _cmd_report
from geodesy.cli.triangulate import _cmd_triangulate
from geodesy.exceptions import ConvergenceError, GeodesyError, OptionError, StationFileError
from geodesy.options import options_table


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
    scheduler_flag(bat, "the epochs", "in this process")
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
