"""The architecture, checked on the import statements (static: importing any submodule
runs ``geodesy/__init__``, which imports everything)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "geodesy"
ESTIMATORS = ("geodesy.similarity", "geodesy.deformation", "geodesy.pairing")


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
    return names


@pytest.mark.parametrize(
    "path",
    [PACKAGE / "stations.py", PACKAGE / "options.py", *sorted((PACKAGE / "io").glob("*.py"))],
    ids=lambda p: str(p.relative_to(PACKAGE)),
)
def test_readers_and_leaves_import_no_estimator(path: Path) -> None:
    bad = {m for m in _imports(path) if m.startswith(ESTIMATORS)}
    assert not bad, f"{path.name} imports {bad}"


def test_the_library_never_imports_the_app() -> None:
    for path in PACKAGE.rglob("*.py"):
        bad = {m for m in _imports(path) if m == "app" or m.startswith("app.")}
        assert not bad, f"{path} imports {bad}"
