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
    [PACKAGE / "stations.py", PACKAGE / "options.py", *sorted((PACKAGE / "io").rglob("*.py"))],
    ids=lambda p: str(p.relative_to(PACKAGE)),
)
def test_readers_and_leaves_import_no_estimator(path: Path) -> None:
    bad = {m for m in _imports(path) if m.startswith(ESTIMATORS)}
    assert not bad, f"{path.name} imports {bad}"


def test_the_library_never_imports_the_app() -> None:
    for path in PACKAGE.rglob("*.py"):
        bad = {m for m in _imports(path) if m == "app" or m.startswith("app.")}
        assert not bad, f"{path} imports {bad}"


def _module_graph(package: Path) -> dict[str, set[str]]:
    """Module -> the modules of ``package`` it imports, every import counted: at module
    level, inside functions and under ``TYPE_CHECKING`` (a cycle of types is a cycle of
    design). ``from pkg import name`` is an edge to ``pkg.name`` when that is a module,
    else to ``pkg``. The top-level ``__init__``, the public face that imports everything,
    is left out."""
    root = package.parent
    modules = {
        ".".join(p.relative_to(root).with_suffix("").parts).removesuffix(".__init__"): p
        for p in package.rglob("*.py")
    }
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        if name == package.name:
            continue
        here = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
        edges = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:  # relative: from the package of this module
                    parts = here[: len(here) - node.level + 1]
                    base = ".".join([*parts, base] if base else parts)
                for alias in node.names:
                    full = f"{base}.{alias.name}"
                    edges.add(full if full in modules else base)
            elif isinstance(node, ast.Import):
                edges.update(a.name for a in node.names)
        graph[name] = {e for e in edges if e in modules and e not in (name, package.name)}
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


@pytest.mark.parametrize("package", [PACKAGE, PACKAGE.parent / "app"], ids=lambda p: p.name)
def test_no_import_cycle(package: Path) -> None:
    graph = _module_graph(package)
    assert len(graph) > 20
    assert not _cycles(graph)


def test_the_cycle_check_finds_a_cycle_through_type_checking(tmp_path: Path) -> None:
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("from pkg import a, b\n")
    (pkg / "a.py").write_text("from pkg.sub import c\n")
    (pkg / "b.py").write_text("import pkg.a\n")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "c.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from ..b import B\n"
    )
    graph = _module_graph(pkg)
    assert graph["pkg.sub.c"] == {"pkg.b"}
    assert _cycles(graph) == [["pkg.a", "pkg.b", "pkg.sub.c"]]


def test_test_modules_share_helpers_only_through_support_modules() -> None:
    """A test module imports no other test module: what tests share lives in conftest or
    a support module (``tests/app/slope.py``, ``tests/networks.py``, ...)."""
    tests = Path(__file__).resolve().parent
    bad = [
        f"{path.relative_to(tests)} imports {m}"
        for path in sorted(tests.rglob("test_*.py"))
        for m in _imports(path)
        if m.startswith("tests.") and m.rsplit(".", 1)[-1].startswith("test_")
    ]
    assert not bad, "\n".join(bad)


MAX_LINES = 400
LONGER = {
    "geodesy/deformation/batch.py": "the batched analysis is one detection loop over epochs; "
    "its station algebra is shared with the single analysis (station_tests)",
    "geodesy/similarity/batch_fit.py": "the kernels of the batch are one vectorised iteration "
    "and its result, each a few lines that read together",
    "geodesy/timeseries/noise.py": "the precisions of a series with gaps and the likelihood "
    "they serve are one algorithm (the Toeplitz algebra is apart, in toeplitz.py)",
    "app/services/datasets.py": "the store of uploads: validation, atomic storage, reading "
    "and cleaning up belong to one object",
    "app/services/jobs.py": "the job runner: one method pair (submit, run) per job kind",
}
"""The source files longer than :data:`MAX_LINES`, each with its reason."""


def test_no_source_file_is_long_without_a_stated_reason() -> None:
    root = PACKAGE.parent
    long = {
        str(p.relative_to(root)): n
        for top in ("geodesy", "app")
        for p in sorted((root / top).rglob("*.py"))
        if (n := len(p.read_text().splitlines())) > MAX_LINES
    }
    assert set(long) <= set(LONGER), {p: n for p, n in long.items() if p not in LONGER}
    assert all(p in long for p in LONGER), [p for p in LONGER if p not in long]  # keep it true
