"""The services raise domain errors; the edge maps them, each in one place: HTTP statuses
and problem documents in ``app.errors``, exit codes in ``app.cli``."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

import app
from app.cli import exit_code
from app.errors import problem_of
from app.services import errors
from app.services.errors import LibraryError, ServiceError
from geodesy.cli import EXIT_CONVERGENCE, EXIT_INPUT, EXIT_USAGE
from geodesy.exceptions import ConvergenceError, FrameError, OptionError, TimeBudgetError
from tests.app.conftest import assert_problem, post_similarity, upload_series

APP = Path(app.__file__).parent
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


SERVICES = [*sorted((APP / "services").rglob("*.py")), *sorted((APP / "cli").rglob("*.py"))]


@pytest.mark.parametrize("path", SERVICES, ids=lambda p: str(p.relative_to(APP)))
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
TITLES = {  # the problem documents' titles and types are part of the API
    "NotFoundError": "Not found",
    "ConflictError": "Conflict",
    "BusyError": "Busy",
    "QueueFullError": "Too many requests",
    "InvalidRequestError": "Invalid request",
    "InvalidDataError": "Invalid data",
    "InvalidFileError": "Invalid file",
    "InvalidWebhookError": "Invalid webhook",
    "InvalidReferenceError": "Invalid reference",
    "NotGeocentricError": "Not geocentric",
    "TooManyStationsError": "Too many stations",
    "JobInterruptedError": "Interrupted",
    "InternalError": "Internal error",
}
USAGE = {"NotFoundError", "ConflictError", "QueueFullError", "BusyError"}


@pytest.mark.parametrize("cls", REFUSALS, ids=lambda c: c.__name__)
def test_each_refusal_has_its_status_title_exit_code_and_fields(cls) -> None:
    err = cls("station 'A' is wrong", station="A")
    assert set(TITLES) == {c.__name__ for c in REFUSALS}
    assert problem_of(err) == {
        "title": TITLES[cls.__name__],
        "status": STATUSES.get(cls.__name__, 422),
        "detail": "station 'A' is wrong",
        "station": "A",
    }
    assert exit_code(err) == (EXIT_USAGE if cls.__name__ in USAGE else EXIT_INPUT)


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
    assert exit_code(LibraryError.of(converge)) == EXIT_CONVERGENCE
    assert exit_code(LibraryError.of(OptionError("alpha"))) == EXIT_INPUT
    # a failure that came back from another process, by name, rewritten for the user
    named = LibraryError("ConvergenceError", "epoch 3: no convergence")
    assert problem_of(named)["title"] == "Did not converge"
    assert exit_code(named) == EXIT_CONVERGENCE


# what an error tells a client: no internal detail


def test_an_internal_error_names_only_a_request_id(app_client, monkeypatch, geodesy_log) -> None:
    import app.services.similarity as service

    def broken(*_args, **_kwargs):
        raise RuntimeError("SELECT * FROM secrets WHERE path = '/srv/geodesy/var/x.db'")

    monkeypatch.setattr(service, "compute", broken)
    with app_client() as c:
        raw = TestClient(c.app, raise_server_exceptions=False, base_url="http://127.0.0.1")
        r = post_similarity(raw, lambda body: None)
    body = assert_problem(r, 500, "internal error")
    assert "SELECT" not in r.text and "/srv" not in r.text and "RuntimeError" not in r.text
    assert r.headers["x-request-id"] == body["request_id"]
    assert r.headers["connection"] == "close"  # the server drops it after a 500
    logged = [rec for rec in geodesy_log if body["request_id"] in rec.getMessage()]
    assert logged and "SELECT * FROM secrets" in (logged[0].exc_text or str(logged[0].exc_info))


def test_messages_name_uploaded_files_not_stored_paths(client, datasets) -> None:
    body = {
        "source": {"dataset": datasets["istanbul_1997-10.csv"]},
        "target": {"dataset": datasets["sinex/auspos_str1_excerpt.snx"]},
    }
    problem = assert_problem(client.post("/v1/analyses", json=body), 422, "common")
    root = str(client.app.state.store.root)
    assert root not in problem["detail"] and "/datasets/" not in problem["detail"]
    assert "'istanbul_1997-10.csv'" in problem["detail"]
    ts = upload_series(client)
    r = client.get(f"/v1/datasets/{ts}/stations", params={"epoch": "1990.0"})
    problem = assert_problem(r, 422, "COVE.tenv3")
    assert "file0" not in problem["detail"] and root not in problem["detail"]


def test_readiness_names_no_database_host(app_client, tmp_path: Path) -> None:
    with app_client() as c:
        c.app.state.db.engine.dispose()
        c.app.state.db.ping = lambda: (_ for _ in ()).throw(OSError("10.1.2.3:5432 refused"))
        r = c.get("/readyz")
    problem = assert_problem(r, 503, "not reachable")
    assert "10.1.2.3" not in r.text and "5432" not in r.text and problem["status"] == 503
