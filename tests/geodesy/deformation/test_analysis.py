"""Stable-point detection: seeded simulations with a known moved subset, Istanbul, errors."""

from __future__ import annotations

import dataclasses
from itertools import combinations

import numpy as np
import pytest
from scipy import stats

from experiments.detection_rates import simulate
from geodesy import (
    DETECTIONS,
    GeodesyError,
    OptionError,
    analyze_deformation,
    estimate_similarity,
)
from geodesy.deformation import detection
from geodesy.deformation.results import STATION_FIELDS, StationArrays, StationRecord
from tests.networks import make_network, perturb

SHIFT_M = (0.025, -0.020, 0.050)  # E, N, U: about 4-6 sigma of a displacement


@pytest.mark.parametrize(
    ("detection", "n"), [("exclusion", 30), ("robust", 30), ("combinatorial", 10)]
)
def test_a_known_moved_subset_is_found(detection: str, n: int) -> None:
    """30 seeded trials; 3 stations moved. Rates for 500 trials: README / experiments."""
    r = simulate(detection, trials=30, n=n, moved=3, shift_m=SHIFT_M)
    assert r.exact >= 0.7
    assert r.missed <= 0.1
    assert r.false_alarm <= 0.02  # per stable station
    assert 0.8 < r.z_rms < 1.25  # displacement errors consistent with their sigmas


def test_istanbul(istanbul) -> None:
    """With the seed's covariances taken as absolute no subset of >= 3 stations is congruent."""
    src, tgt = istanbul
    args = (src.xyz, tgt.xyz, src.cov, tgt.cov)
    ex = analyze_deformation(*args, ids=src.ids)
    assert not ex.decided and not ex.global_test.passed
    assert ex.moved_ids == ("IST1", "IST2")  # the two largest station tests, excluded first
    assert ex.history[-1].startswith("cannot exclude IST3")
    comb = analyze_deformation(*args, ids=src.ids, detection="combinatorial")
    assert not comb.decided
    assert comb.history[-1].startswith("no subset of 3 or more stations passes")


def test_relative_covariances_use_f_tests(istanbul) -> None:
    src, tgt = istanbul
    r = analyze_deformation(
        src.xyz, tgt.xyz, src.cov, tgt.cov, ids=src.ids, variance_known=False, prior_dof=20
    )
    assert r.global_test.distribution.startswith("F(")


def test_rigid_model_and_records() -> None:
    rng = np.random.default_rng(4)
    net = make_network(rng, n=8, scale=1.0)
    src = perturb(rng, net.source_true, net.source_cov)
    tgt = perturb(rng, net.target_true, net.target_cov)
    r = analyze_deformation(
        src, tgt, net.source_cov, net.target_cov, model="rigid", ids=list("ABCDEFGH")
    )
    assert r.similarity.model == "rigid" and r.similarity.dof == 3 * len(r.stable_ids) - 6
    rec = r.station("C")
    assert (
        rec.covariance_enu_m2.shape == (3, 3)
        and rec.ellipse.semi_major_m >= rec.ellipse.semi_minor_m
    )
    assert np.all(rec.mdb_enu_m > 0)
    with pytest.raises(KeyError):
        r.station("Z")


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"detection": "magic"}, "`detection` must be one of .*, got 'magic'"),
        ({"alpha": 1.5}, "`alpha` must be < 1, got 1.5"),
        ({"ids": ["A", "A", "B", "C", "D", "E"]}, "ids must be unique"),
    ],
)
def test_bad_arguments(kwargs, message: str) -> None:
    rng = np.random.default_rng(5)
    net = make_network(rng, n=6)
    with pytest.raises(ValueError, match=message):
        analyze_deformation(
            net.source_true, net.target_true, net.source_cov, net.target_cov, **kwargs
        )


def test_errors_name_the_function_called() -> None:
    """The analysis checks its points and fits through the estimator's code; its errors
    still name analyze_deformation, the function the user called."""
    x = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]) + 6.4e6
    c = np.broadcast_to(np.eye(3) * 1e-6, (3, 3, 3))
    bad = x.copy()
    bad[1, 0] = np.nan
    cases = [
        ((bad, x, c, c), "`source` of station 1 \\('B'\\) holds NaN"),
        ((x, x.copy(), c, c), "the stations are collinear"),
        ((x[:2], x[:2].copy(), c[:2], c[:2]), "need at least 3 stations"),
    ]
    for args, message in cases:
        with pytest.raises(GeodesyError, match=f"^analyze_deformation: {message}"):
            analyze_deformation(*args, ids=list("ABC")[: len(args[0])])


def _exhaustive(src, tgt, scov, tcov, inflation: float) -> tuple[str, ...]:
    """The largest subset passing chi2 at 5 % (ties: smallest J), every subset fitted."""
    n = len(src)
    for size in range(n, 2, -1):
        best = None
        for subset in combinations(range(n), size):
            idx = list(subset)
            fit = estimate_similarity(src[idx], tgt[idx], scov[idx], tcov[idx])
            passes = 2 * fit.cost / inflation <= stats.chi2.ppf(0.95, 3 * size - 7)
            if passes and (best is None or fit.cost < best[0]):
                best = (fit.cost, subset)
        if best is not None:
            return tuple(str(a) for a in best[1])
    return tuple(str(a) for a in range(n))


@pytest.mark.parametrize("seed", range(6))
def test_combinatorial_pruning_is_exact(seed: int) -> None:
    """The pruned search takes the subset that fitting every subset takes."""
    rng = np.random.default_rng(100 + seed)
    n = 7
    net = make_network(rng, n=n)
    src = perturb(rng, net.source_true, net.source_cov)
    tgt = perturb(rng, net.target_true, net.target_cov)
    moved = rng.choice(n, size=2, replace=False)
    tgt[moved] += rng.normal(scale=0.02, size=(2, 3))  # a few sigma: not always found
    inflation = [1.0, 0.5, 2.0][seed % 3]  # covariances too optimistic / too pessimistic
    res = analyze_deformation(
        src,
        tgt,
        net.source_cov,
        net.target_cov,
        detection="combinatorial",
        variance_known=False,
        prior_variance=inflation,
    )
    assert res.stable_ids == _exhaustive(src, tgt, net.source_cov, net.target_cov, inflation)
    if len(res.history) >= 4:  # down to 4 stations: the triples were fitted and used
        assert "ruled out by a triple" in " ".join(res.history)


def test_combinatorial_beyond_twelve_stations_and_its_limits(monkeypatch) -> None:
    rng = np.random.default_rng(6)
    net = make_network(rng, n=13)
    src = perturb(rng, net.source_true, net.source_cov)
    tgt = perturb(rng, net.target_true, net.target_cov) + np.array([[0.2, 0, 0]] + [[0, 0, 0]] * 12)
    args = (src, tgt, net.source_cov, net.target_cov)
    res = analyze_deformation(*args, detection="combinatorial")
    assert res.decided and res.moved_ids == ("0",)
    # the whole set, then the 13 subsets of 12: fewer than the 286 triples, so no triple
    assert res.history[-1].endswith(f"({1 + 13} fits in all).")
    monkeypatch.setattr(detection, "COMBINATORIAL_MAX_FITS", 10)
    with pytest.raises(OptionError, match=r"13 stations needs more than 10 fits here"):
        analyze_deformation(*args, detection="combinatorial")
    big = make_network(rng, n=17)
    with pytest.raises(OptionError, match="limited to 16 stations"):
        analyze_deformation(
            big.source_true, big.target_true, big.source_cov, big.target_cov,
            detection="combinatorial",
        )  # fmt: skip


def test_every_detection_has_its_search() -> None:
    assert set(detection.STRATEGIES) == set(DETECTIONS)


def test_the_arrays_hold_the_records_figures(istanbul) -> None:
    """``result.arrays`` has every figure of a station record (the same names, the stations
    on the leading axis), and ``StationArrays.empty`` the shapes the analysis gives."""
    a, b = istanbul
    result = analyze_deformation(a.xyz, b.xyz, a.cov, b.cov, ids=a.ids)
    per_station = {f.name for f in dataclasses.fields(StationRecord)}
    assert per_station - set(STATION_FIELDS) == {"id", "stable", "moved", "ellipse"}
    empty = StationArrays.empty(2, len(a.ids))
    for name in STATION_FIELDS:
        column = getattr(result.arrays, name)
        assert getattr(empty, name).shape == (2, *column.shape), name
        assert getattr(empty, name).dtype == column.dtype, name
        for k, record in enumerate(result.stations):
            np.testing.assert_array_equal(getattr(record, name), column[k], err_msg=name)
