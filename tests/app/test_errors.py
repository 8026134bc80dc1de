"""The services raise domain errors; the edge maps them, each in one place: HTTP statuses
and problem documents in ``app.errors``, exit codes in ``app.cli``."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import pytest

from app import cli
from app.errors import problem_of
from app.services import errors
from app.services.errors import LibraryError, ServiceError
from geodesy.exceptions import ConvergenceError, FrameError, OptionError, TimeBudgetError

APP = Path(cli.__file__).parent
HTTP_NAMES = {"ProblemError", "HTTPException", "JSONResponse", "status_code"}


def _http_uses(path: Path, root: Path = APP.parent) -> list[str]:
    """What in ``path`` speaks HTTP: the web framework imported, ``ProblemError`` or a
    response named, or a problem document (``title`` and ``status``) written by hand."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        where = f"{path.relative_to(root)}:{getattr(node, 'lineno', 0)}"
        if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] in (
            "fastapi",
            "starlette",
        ):
            found.append(f"{where} imports {node.module}")
        elif isinstance(node, ast.Name | ast.alias):  # not the webhooks' http.client.HTTPException
            name = node.id if isinstance(node, ast.Name) else node.name
            if name in HTTP_NAMES:
                found.append(f"{where} uses {name}")
        elif isinstance(node, ast.Dict):
            keys = {k.value for k in node.keys if isinstance(k, ast.Constant)}
            if {"status", "title"} <= keys:
                found.append(f"{where} writes a status")
    return sorted(found)


SERVICES = [*sorted((APP / "services").glob("*.py")), APP / "cli.py"]


@pytest.mark.parametrize("path", SERVICES, ids=lambda p: p.name)
def test_no_http_status_in_the_services_or_the_command_line(path: Path) -> None:
    assert not _http_uses(path)


def test_the_check_sees_http(tmp_path: Path) -> None:
    (tmp_path / "probe.py").write_text(
        "from fastapi import status\n"
        "from app.errors import ProblemError\n"
        "def f():\n"
        "    raise ProblemError(404, 'Not found', 'no x')\n"
        "def g():\n"
        "    return {'title': 'Busy', 'status': 503}\n"
    )
    assert _http_uses(tmp_path / "probe.py", tmp_path) == [
        "probe.py:1 imports fastapi",
        "probe.py:2 uses ProblemError",
        "probe.py:4 uses ProblemError",
        "probe.py:6 writes a status",
    ]


REFUSALS = [
    cls
    for _, cls in inspect.getmembers(errors, inspect.isclass)
    if issubclass(cls, ServiceError) and cls not in (ServiceError, LibraryError)
]
STATUSES = {
    "NotFoundError": 404,
    "ConflictError": 409,
    "QueueFullError": 429,
    "BusyError": 503,
    "JobInterruptedError": 500,
    "InternalError": 500,
}
USAGE = {"NotFoundError", "ConflictError", "QueueFullError", "BusyError"}


@pytest.mark.parametrize("cls", REFUSALS, ids=lambda c: c.__name__)
def test_each_refusal_has_its_status_title_exit_code_and_fields(cls) -> None:
    err = cls("station 'A' is wrong", station="A")
    assert problem_of(err) == {
        "title": cls.title,
        "status": STATUSES.get(cls.__name__, 422),
        "detail": "station 'A' is wrong",
        "station": "A",
    }
    assert cli.exit_code(err) == (cli.EXIT_USAGE if cls.__name__ in USAGE else cli.EXIT_INPUT)


def test_library_errors_keep_their_class_name_option_and_title() -> None:
    frame = problem_of(FrameError("frame: 'ITRF1066' is not known", option="frame"))
    assert frame == {
        "title": "Invalid data",
        "status": 422,
        "detail": "frame: 'ITRF1066' is not known",
        "error": "FrameError",
        "option": "frame",
    }
    converge = ConvergenceError("no convergence", iterations=3, last_step_norm=1.0)
    assert problem_of(converge)["title"] == "Did not converge"
    assert problem_of(TimeBudgetError("slow"))["title"] == "Over the time budget"
    assert cli.exit_code(LibraryError.of(converge)) == cli.EXIT_CONVERGENCE
    assert cli.exit_code(LibraryError.of(OptionError("alpha"))) == cli.EXIT_INPUT
    # a failure that came back from another process, by name, rewritten for the user
    named = LibraryError("ConvergenceError", "epoch 3: no convergence")
    assert problem_of(named)["title"] == "Did not converge"
    assert cli.exit_code(named) == cli.EXIT_CONVERGENCE
