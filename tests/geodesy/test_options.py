"""Every option does what it says, and the library, the CLI and the service agree.

The same two epoch files are estimated through the three faces with the same
options; the numbers must be identical (not close: the same computation), and
each option must change what it documents.
"""

from __future__ import annotations

import dataclasses
import inspect
import json
from pathlib import Path

import numpy as np
import pytest

from app.schemas import AnalysisRequest, BatchRequest, SimilarityRequest
from geodesy import (
    AnalysisOptions,
    ConvergenceError,
    EstimationOptions,
    OptionError,
    SimilarityOptions,
    analyze_deformation,
    estimate_similarity,
    pair_epochs,
    read_stations,
)
from geodesy.cli import main
from geodesy.cli.main import _parser
from geodesy.io import write_station_csv
from geodesy.options import option_fields, options_table
from geodesy.report.serialize import similarity_fields
from geodesy.stations import StationSet
from tests.app.conftest import assert_problem, epoch_json, make_client
from tests.networks import make_network, perturb

COMPARED = ("parameters", "sigmas", "covariance", "iterations", "cost_trace", "converged")
CENTRE_M = (4.0e6, 2.5e6, 4.1e6)
COMBINATIONS = [
    {},
    {"initial": "identity"},
    {"conditioning": False, "tol": 1e-6},
    {"initial": "identity", "tol": 1e-2},
    {"model": "rigid", "uncertainty": "aposteriori"},
    {"method": "gauss_newton", "initial": "identity", "max_iter": 8},
    {"method": "gauss_helmert", "centre": list(CENTRE_M)},
    {"method": "isotropic", "uncertainty": "aposteriori"},
]


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    with make_client(tmp_path_factory.mktemp("service")) as c:
        yield c


@pytest.fixture(scope="module")
def epochs(tmp_path_factory) -> tuple[Path, Path]:
    """Two epoch CSVs of a noisy 8-station network rotated by ~20 mas about the geocentre."""
    rng = np.random.default_rng(20261212)
    net = make_network(rng, n=8, rotvec_rad=np.array([1e-4, -1e-4, 5e-5]))
    folder = tmp_path_factory.mktemp("epochs")
    paths = []
    for name, true, cov in (
        ("from.csv", net.source_true, net.source_cov),
        ("to.csv", net.target_true, net.target_cov),
    ):
        ids = tuple(f"S{k:02d}" for k in range(len(true)))
        xyz = perturb(rng, true, cov)
        write_station_csv(StationSet(ids, xyz, cov, np.full(len(ids), np.nan)), folder / name)
        paths.append(folder / name)
    return paths[0], paths[1]


def _library(paths: tuple[Path, Path], options: dict) -> dict:
    a, b = (read_stations(p) for p in paths)
    r = estimate_similarity(a.xyz, b.xyz, a.cov, b.cov, options=EstimationOptions(**options))
    return similarity_fields(r)


def _flags(options: dict) -> list[str]:
    """CLI flags for ``options`` (the rules of geodesy.cli: dashes, --no-x, X,Y,Z)."""
    out = []
    for name, value in options.items():
        flag = "--" + name.replace("_", "-")
        if isinstance(value, bool):
            out.append(flag if value else "--no-" + name.replace("_", "-"))
        elif isinstance(value, list):
            out += [flag, ",".join(repr(v) for v in value)]
        else:
            out += [flag, str(value)]
    return out


def _cli(paths: tuple[Path, Path], options: dict, capsys) -> dict:
    capsys.readouterr()
    assert main(["estimate", str(paths[0]), str(paths[1]), "--json", *_flags(options)]) == 0
    return json.loads(capsys.readouterr().out)


def _service(client, paths: tuple[Path, Path], options: dict, **extra):
    body = {"source": epoch_json(paths[0]), "target": epoch_json(paths[1]), **options, **extra}
    return client.post("/v1/similarity", json=body)


@pytest.mark.parametrize("options", COMBINATIONS, ids=lambda o: ",".join(o) or "defaults")
def test_three_faces_give_identical_numbers(epochs, client, capsys, options: dict) -> None:
    lib = _library(epochs, options)
    cli = _cli(epochs, options, capsys)
    r = _service(client, epochs, options, detection="none")  # all stations: the plain estimate
    assert r.status_code == 200, r.text
    svc = r.json()
    for key in COMPARED:
        assert cli[key] == lib[key], key
        assert svc[key] == lib[key], key
    assert lib["method"] == options.get("method", "modified_gauss_helmert")
    assert svc["uncertainty"] == cli["uncertainty"] == options.get("uncertainty", "apriori")


def test_each_estimation_option_changes_what_it_says(epochs) -> None:
    base = _library(epochs, {})
    identity = _library(epochs, {"initial": "identity"})
    assert identity["cost_trace"][0] > 1e3 * base["cost_trace"][0]  # the identity is far off
    assert identity["iterations"] > base["iterations"]
    loose = _library(epochs, {"initial": "identity", "tol": 1e-2})
    assert loose["iterations"] < identity["iterations"]
    raw = _library(epochs, {"conditioning": False, "tol": 1e-6})
    assert raw["cost_trace"] != base["cost_trace"]  # raw coordinates: J noisy in its last digits
    np.testing.assert_allclose(raw["cost"], base["cost"], rtol=1e-6)
    centred = _library(epochs, {"centre": list(CENTRE_M)})
    assert centred["cost_trace"][1:] != base["cost_trace"][1:]  # another centring point ...
    np.testing.assert_allclose(centred["parameters"], base["parameters"], rtol=1e-9)  # ... same fit
    post = _library(epochs, {"uncertainty": "aposteriori"})
    np.testing.assert_allclose(
        post["sigmas"], np.array(base["sigmas"]) * np.sqrt(base["variance_factor"]), rtol=1e-14
    )
    assert post["parameters"] == base["parameters"]
    rigid = _library(epochs, {"model": "rigid"})
    assert rigid["scale"] == 1.0 and rigid["dof"] == base["dof"] + 1


def test_max_iter_reached_is_a_convergence_error_on_every_face(epochs, client, capsys) -> None:
    options = {"initial": "identity", "tol": 0.0, "max_iter": 1}
    with pytest.raises(ConvergenceError, match="did not converge in 1 iterations") as info:
        _library(epochs, options)
    assert info.value.result is not None and not info.value.result.converged
    assert main(["estimate", *map(str, epochs), *_flags(options)]) == 4
    assert "did not converge in 1 iterations" in capsys.readouterr().err
    body = assert_problem(_service(client, epochs, options), 422, "did not converge")
    assert body["title"] == "Did not converge"


def test_analysis_gets_every_estimation_option(epochs, client) -> None:
    """The bug this module was written for: the analysis dropped initial, tol, ..."""
    a, b = (read_stations(p) for p in epochs)
    args = (a.xyz, b.xyz, a.cov, b.cov)
    base = analyze_deformation(*args, ids=a.ids)
    for change in ({"initial": "identity"}, {"conditioning": False, "tol": 1e-6}):
        lib = analyze_deformation(*args, ids=a.ids, **change)
        assert lib.similarity.cost_trace != base.similarity.cost_trace, change
        svc = _service(client, epochs, change).json()  # detection: the default, as here
        assert svc["cost_trace"] == list(lib.similarity.cost_trace)
        assert svc["stable_ids"] == list(lib.stable_ids)
    with pytest.raises(ConvergenceError):
        analyze_deformation(*args, ids=a.ids, initial="identity", tol=0.0, max_iter=1)


def test_analysis_options_change_the_tests(epochs) -> None:
    pair = pair_epochs(*(read_stations(p) for p in epochs))
    base = pair.analyze(AnalysisOptions(detection="none"))
    strict = pair.analyze(AnalysisOptions(detection="none", alpha=0.001))
    assert strict.global_test.critical_value > base.global_test.critical_value
    powerful = pair.analyze(AnalysisOptions(detection="none", power=0.95))
    assert np.all(powerful.stations[0].mdb_enu_m > base.stations[0].mdb_enu_m)
    relative = pair.analyze(AnalysisOptions(detection="none", variance_known=False, prior_dof=10))
    assert relative.global_test.distribution.startswith("F(")
    scaled = pair.analyze(AnalysisOptions(detection="none", prior_variance=4.0))
    assert scaled.global_test.statistic == pytest.approx(base.global_test.statistic / 4)


def test_the_cli_analysis_uses_the_options(epochs, capsys) -> None:
    pair = pair_epochs(*(read_stations(p) for p in epochs))
    lib = pair.analyze(AnalysisOptions(initial="identity", alpha=0.01))
    capsys.readouterr()
    main(["analyze", *map(str, epochs), "--initial", "identity", "--alpha", "0.01"])
    out = capsys.readouterr().out
    assert f"NUMBER OF ITERATIONS    {lib.similarity.iterations}\n" in out
    assert "alpha 0.01," in out


def test_options_and_keywords_are_exclusive() -> None:
    x = np.eye(3) * 1e3 + 1.0
    cov = np.broadcast_to(np.eye(3) * 1e-6, (3, 3, 3))
    with pytest.raises(OptionError, match="not both"):
        estimate_similarity(x, x, cov, cov, options=EstimationOptions(), method="gauss_newton")
    with pytest.raises(OptionError, match="options= must be of type EstimationOptions, got dict"):
        estimate_similarity(x, x, cov, cov, options={"method": "gauss_newton"})
    with pytest.raises(OptionError, match="must be of type AnalysisOptions, got EstimationOptions"):
        analyze_deformation(x, x, cov, cov, options=EstimationOptions())
    with pytest.raises(OptionError, match="`max_iter` must be >= 1"):
        EstimationOptions(max_iter=0)
    with pytest.raises(OptionError, match="`centre` must be 3 numbers"):
        EstimationOptions(centre=(1.0, 2.0))
    assert AnalysisOptions(alpha=0.01).estimation == EstimationOptions()


def test_cli_rejects_an_option_out_of_bounds(capsys) -> None:
    data = Path(__file__).resolve().parents[2] / "data"
    files = [str(data / "istanbul_1997-10.csv"), str(data / "istanbul_1998-03.csv")]
    assert main(["analyze", *files, "--alpha", "1.5"]) == 2
    assert "`alpha` must be < 1, got 1.5" in capsys.readouterr().err


# --- one default per option: the CLI and the OpenAPI document are derived -------------


def _subcommand(name: str):
    sub = next(a for a in _parser({})._actions if a.dest == "command")
    return sub.choices[name]


@pytest.mark.parametrize(
    ("command", "cls"),
    [
        ("estimate", EstimationOptions),
        ("batch", EstimationOptions),
        ("analyze", AnalysisOptions),
        ("report", AnalysisOptions),
    ],
)
def test_cli_has_every_option_with_its_default(command: str, cls: type) -> None:
    actions = {a.dest: a for a in _subcommand(command)._actions}
    for f in option_fields(cls):
        assert f.name in actions, f"{command} lacks --{f.name.replace('_', '-')}"
        assert actions[f.name].default == f.default, f.name
        if f.choices is not None:
            assert tuple(actions[f.name].choices) == f.choices, f.name
    extra = {a for a in actions if a in {g.name for g in option_fields(AnalysisOptions)}}
    assert extra == {f.name for f in option_fields(cls)}  # no analysis flag on estimate


@pytest.mark.parametrize(
    ("model", "cls"),
    [
        (SimilarityRequest, SimilarityOptions),
        (AnalysisRequest, AnalysisOptions),
        (BatchRequest, EstimationOptions),
    ],
)
def test_openapi_has_every_option_with_its_default(client, model, cls: type) -> None:
    schema = client.get("/openapi.json").json()["components"]["schemas"][model.__name__]
    props = schema["properties"]
    for f in option_fields(cls):
        assert f.name in props, f"{model.__name__} lacks {f.name}"
        # FastAPI leaves out "default": null; the field is then optional all the same
        assert props[f.name].get("default") == dataclasses.asdict(cls())[f.name], f.name
        assert f.name not in schema.get("required", []), f.name
        assert props[f.name]["description"] == f.doc
        if f.choices is not None:
            assert props[f.name]["enum"] == list(f.choices), f.name
        for key, limit in f.bounds.items():
            json_key = {"gt": "exclusiveMinimum", "lt": "exclusiveMaximum"}.get(key, key)
            json_key = {"ge": "minimum", "le": "maximum"}.get(json_key, json_key)
            number = next(s for s in props[f.name].get("anyOf", [props[f.name]]) if "type" in s)
            assert number[json_key] == limit, f.name


def test_the_docs_show_the_options_table_of_the_code() -> None:
    page = (Path(__file__).resolve().parents[2] / "docs" / "options.md").read_text()
    assert options_table() in page  # regenerate with `geodesy options`


@pytest.mark.parametrize(
    ("function", "cls"),
    [(estimate_similarity, EstimationOptions), (analyze_deformation, AnalysisOptions)],
)
def test_the_keywords_of_a_function_are_its_options(function, cls) -> None:
    """The public functions spell their options out as keywords (so that ``help()`` and
    editors show them) and build the options object from them: the keywords must be the
    fields of the options class with its defaults, or one would be dropped without a
    word."""
    not_options = {"cross_cov", "options", "ids"}
    keywords = {
        name: p.default
        for name, p in inspect.signature(function).parameters.items()
        if p.kind is p.KEYWORD_ONLY and name not in not_options
    }
    fields = {f.name: f.default for f in dataclasses.fields(cls)}
    assert keywords == fields
