"""Every error the library raises is a typed :mod:`geodesy.exceptions` class: the documented
ones, the raise statements, and what hostile arrays make the estimators raise."""

from __future__ import annotations

import ast
import builtins
import contextlib
import importlib
import inspect
import pkgutil
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import geodesy
from geodesy import exceptions
from geodesy.exceptions import GeodesyError

PACKAGE = Path(geodesy.__file__).parent


def _public_modules() -> list[str]:
    found = pkgutil.walk_packages(geodesy.__path__, "geodesy.")
    return ["geodesy"] + [
        m.name for m in found if not any(p.startswith("_") for p in m.name.split("."))
    ]


def _documented_raises() -> list[tuple[str, str]]:
    """(public name, exception named in its numpydoc ``Raises`` section) pairs."""
    pairs = []
    for name in _public_modules():
        module = importlib.import_module(name)
        for attr in getattr(module, "__all__", ()):
            obj = getattr(module, attr)
            members = [(attr, obj)]
            if inspect.isclass(obj):
                members += [
                    (f"{attr}.{k}", v)
                    for k, v in vars(obj).items()
                    if not k.startswith("_") and callable(v)
                ]
            for label, member in members:
                doc = inspect.getdoc(member) or ""
                section = re.search(r"\nRaises\n-+\n(.*?)(?:\n\S[^\n]*\n-{3,}|\Z)", doc, re.S)
                if section is None:
                    continue
                for line in section.group(1).splitlines():
                    if line and not line[0].isspace():
                        pairs.append((f"{name}.{label}", line.strip()))
    return pairs


DOCUMENTED = _documented_raises()


def test_the_public_api_documents_its_errors() -> None:
    """The walk below is not empty: the estimators and readers document what they raise."""
    names = {n for n, _ in DOCUMENTED}
    assert {"geodesy.estimate_similarity", "geodesy.analyze_deformation"} <= names
    assert any(n.startswith("geodesy.io.") for n in names)


@pytest.mark.parametrize(("where", "error"), DOCUMENTED, ids=lambda v: str(v))
def test_every_documented_error_is_a_geodesy_error(where: str, error: str) -> None:
    cls = getattr(exceptions, error.rsplit(".", 1)[-1], None)
    assert isinstance(cls, type) and issubclass(cls, GeodesyError), (
        f"{where} documents {error}, which is not a geodesy.exceptions class"
    )


BUILTIN_ERRORS = {
    name
    for name, value in vars(builtins).items()
    if isinstance(value, type) and issubclass(value, BaseException)
} - {"SystemExit"} | {"LinAlgError"}  # SystemExit: how a command line ends


def _raised_name(node: ast.Raise) -> str | None:
    exc = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
    if isinstance(exc, ast.Attribute):
        return exc.attr
    return exc.id if isinstance(exc, ast.Name) else None


def _caught(handler: ast.ExceptHandler) -> set[str]:
    kinds = handler.type.elts if isinstance(handler.type, ast.Tuple) else [handler.type]
    return {k.attr if isinstance(k, ast.Attribute) else getattr(k, "id", "") for k in kinds}


def _escaping_builtin_raises(path: Path, root: Path = PACKAGE.parent) -> list[str]:
    """``raise ValueError(...)`` (any builtin, or numpy's LinAlgError) not inside a ``try``
    of the same function that catches it: the internal signals of a parser are allowed."""
    tree = ast.parse(path.read_text())
    parents = {child: node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}
    bad = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Raise) or node.exc is None:
            continue
        name = _raised_name(node)
        if name not in BUILTIN_ERRORS:
            continue
        child: ast.AST = node
        up = parents.get(node)
        while up is not None and not isinstance(up, ast.FunctionDef | ast.AsyncFunctionDef):
            caught = [_caught(h) for h in up.handlers] if isinstance(up, ast.Try) else []
            if child in getattr(up, "body", ()) and any(name in c for c in caught):
                break
            child, up = up, parents.get(up)
        else:
            bad.append(f"{path.relative_to(root)}:{node.lineno} raises {name}")
    return sorted(bad)


def test_no_builtin_error_escapes_a_library_function() -> None:
    bad = [
        line for path in sorted(PACKAGE.rglob("*.py")) for line in _escaping_builtin_raises(path)
    ]
    assert not bad, "\n".join(bad)


def test_the_raise_check_finds_an_escaping_builtin(tmp_path: Path) -> None:
    module = tmp_path / "probe.py"
    module.write_text(
        "import numpy as np\n"
        "def f(x):\n"
        "    try:\n"
        "        raise ValueError('caught')\n"
        "    except (KeyError, ValueError):\n"
        "        pass\n"
        "    if x:\n"
        "        raise np.linalg.LinAlgError('escapes')\n"
        "    raise ValueError('escapes')\n"
    )
    assert _escaping_builtin_raises(module, tmp_path) == [
        "probe.py:8 raises LinAlgError",
        "probe.py:9 raises ValueError",
    ]


# --- hostile arrays: only typed errors escape the estimators ----------------------------

_VALUES = st.sampled_from([0.0, -1.0, 1e-300, 1e300, np.nan, np.inf, -np.inf, 1.0, 6.4e6])


@st.composite
def _hostile_problem(draw):
    """A plausible problem with some entries replaced by hostile values, a wrong count of
    stations, or a block made indefinite, asymmetric or zero."""
    n = draw(st.integers(1, 6))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    src = 6.4e6 + rng.normal(0, 1e4, (n, 3))
    tgt = src + rng.normal(0, 0.01, (n, 3))
    cs = np.tile(np.eye(3) * 1e-4, (n, 1, 1))
    ct = cs.copy()
    arrays = [src, tgt, cs, ct]
    for _ in range(draw(st.integers(0, 3))):
        a = arrays[draw(st.integers(0, 3))]
        index = tuple(draw(st.integers(0, s - 1)) for s in a.shape)
        a[index] = draw(_VALUES)
    kind = draw(st.sampled_from(["as is", "fewer targets", "collinear", "coincident"]))
    if kind == "fewer targets" and n > 1:
        arrays[1] = tgt[:-1]
    elif kind == "collinear":
        arrays[0] = src[:1] + np.outer(np.arange(n), [1.0, 2.0, 3.0])
    elif kind == "coincident":
        arrays[0] = np.repeat(src[:1], n, axis=0)
    return arrays


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(problem=_hostile_problem(), method=st.sampled_from(["modified_gauss_helmert", "isotropic"]))
def test_hostile_arrays_raise_only_geodesy_errors(problem, method) -> None:
    src, tgt, cs, ct = problem
    for call in (
        lambda: geodesy.estimate_similarity(src, tgt, cs, ct, method=method),
        lambda: geodesy.analyze_deformation(src, tgt, cs, ct, method=method),
    ):
        with contextlib.suppress(GeodesyError):  # anything else fails the test
            call()
