"""The ``geodesy`` command line.

Commands: ``estimate`` (the similarity), ``analyze`` (deformation analysis),
``report`` (HTML/Markdown/text report), ``batch`` (many epochs against a reference),
``triangulate`` (3-D points from two calibrated images),
``serve`` (the REST service), ``demo`` (the report of the sample data), ``options``
(the options table), and the commands installed packages add (:data:`PLUGIN_GROUP`:
``monitor``, monitoring networks on the service's store, from ``app.cli``).

Exit codes: 0 success, 2 usage error, 3 invalid input file, 4 failed convergence or
an undecidable analysis. Messages go to stderr, results to stdout.

Modules: :mod:`.common` (exit codes, flags, messages), :mod:`.pairs` (``estimate``,
``analyze``, ``report``, ``demo``), :mod:`.batch`, :mod:`.triangulate` and :mod:`.main`
(the parser, ``serve``, ``options``, the plugins).

Seed 000: N. Yano, K. Kanatani, "Optimal planar scene triangulation", IPSJ SIG
Technical Report (CVIM).
"""

from geodesy.cli.common import (
    EXIT_CONVERGENCE,
    EXIT_INPUT,
    EXIT_OK,
    EXIT_USAGE,
    PLUGIN_GROUP,
    cli_message,
    error_text,
    option_flags,
    progress,
    scheduler_flag,
)
from geodesy.cli.main import main

__all__ = [
    "EXIT_CONVERGENCE",
    "EXIT_INPUT",
    "EXIT_OK",
    "EXIT_USAGE",
    "PLUGIN_GROUP",
    "cli_message",
    "error_text",
    "main",
    "option_flags",
    "progress",
    "scheduler_flag",
]
