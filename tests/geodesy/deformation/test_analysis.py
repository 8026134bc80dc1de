"""Stable-point detection: seeded simulations with a known moved subset, Istanbul, errors."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.detection_rates import simulate
from geodesy import analyze_deformation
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


def test_combinatorial_is_limited_to_small_networks() -> None:
    rng = np.random.default_rng(6)
    net = make_network(rng, n=13)
    src = perturb(rng, net.source_true, net.source_cov)
    tgt = perturb(rng, net.target_true, net.target_cov) + np.array([[0.2, 0, 0]] + [[0, 0, 0]] * 12)
    with pytest.raises(ValueError, match="limited to 12 stations"):
        analyze_deformation(src, tgt, net.source_cov, net.target_cov, detection="combinatorial")
