"""``geodesy monitor``: the commands, and the one map of service refusals to exit codes."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from app.cli.networks import _cmd_import, _cmd_ingest, _cmd_init
from app.cli.parser import parser
from app.cli.status import _cmd_alerts, _cmd_report, _cmd_status
from app.services.errors import (
    BusyError,
    ConflictError,
    LibraryError,
    NotFoundError,
    QueueFullError,
    ServiceError,
)
from geodesy.cli import EXIT_CONVERGENCE, EXIT_INPUT, EXIT_USAGE
from geodesy.exceptions import ConvergenceError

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
