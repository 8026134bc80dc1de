"""estimate_similarity_batch against a loop of estimate_similarity."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from geodesy import estimate_similarity, estimate_similarity_batch
from geodesy.exceptions import GeodesyError, OptionError
from geodesy.options import EstimationOptions
from geodesy.rotation import RAD2MAS
from geodesy.similarity.batch import BATCH_METHODS
from tests.networks import regional_batch


def _assert_equal_to_the_loop(batch, args, mask=None, options=None) -> None:
    src, tgt, cs, ct = args
    for b in range(src.shape[0]):
        keep = slice(None) if mask is None else mask[b]
        try:
            ref = estimate_similarity(
                src[b][keep], tgt[b][keep], cs[b][keep], ct[b][keep], options=options
            )
        except GeodesyError as err:
            assert batch.errors[b] is not None, (b, err)
            assert np.isnan(batch.parameters[b]).all()
            continue
        assert batch.errors[b] is None, (b, batch.errors[b])
        tol = 1e-12 * (np.abs(ref.parameters) + ref.sigmas)
        cost_rtol = 1e-12
        if options is not None and options.method == "isotropic":
            # The closed form takes its rotation from a 4x4 eigenvector: absolute rounding of ~eps
            # rad (not relative, as the iterations' dq), which the origin translation
            # inherits times the distance to the geocentre; the batch's masked means
            # round differently from the loop's.
            eps = np.finfo(float).eps
            rounding = (
                2 * eps * np.r_[np.full(3, np.linalg.norm(ref.centroid)), RAD2MAS * np.ones(3), 0]
            )
            tol = tol + rounding
            # J is taken off the ML optimum there, so it moves to first order with that
            # rounding (by ~1e-11 relative in these networks)
            cost_rtol = 1e-9
        assert np.all(np.abs(batch.parameters[b] - ref.parameters) <= tol), b
        assert batch.cost[b] == pytest.approx(ref.cost, rel=cost_rtol)
        scale = np.sqrt(np.outer(np.diag(ref.covariance), np.diag(ref.covariance)))
        assert np.all(np.abs(batch.covariance[b] - ref.covariance) <= 1e-11 * scale + 1e-300)
        np.testing.assert_allclose(
            batch.centroid_displacement[b], ref.centroid_displacement, rtol=0, atol=1e-12
        )
        assert batch.iterations[b] == ref.iterations and batch.converged[b]
        assert batch.dof[b] == ref.dof


@pytest.mark.parametrize("method", BATCH_METHODS)
@pytest.mark.parametrize("model", ["similarity", "rigid", "translation"])
def test_the_batch_equals_the_loop(method: str, model: str) -> None:
    args = regional_batch(np.random.default_rng(1), 25, 12)
    options = EstimationOptions(method=method, model=model)
    batch = estimate_similarity_batch(*args, options=options)
    assert len(batch) == 25 and batch.ok.all()
    _assert_equal_to_the_loop(batch, args, options=options)


def test_identity_start_equals_the_loop() -> None:
    args = regional_batch(np.random.default_rng(2), 10, 8)
    options = EstimationOptions(initial="identity")
    batch = estimate_similarity_batch(*args, options=options)
    assert batch.ok.all()  # else both paths could agree on failing every problem
    _assert_equal_to_the_loop(batch, args, None, options)


def test_missing_stations_are_masked() -> None:
    rng = np.random.default_rng(3)
    src, tgt, cs, ct = regional_batch(rng, 12, 10)
    mask = rng.random((12, 10)) > 0.3
    mask[:, :3] = True
    src[~mask] = np.nan  # a masked station's values are never read
    cs[~mask] = np.nan
    batch = estimate_similarity_batch(src, tgt, cs, ct, mask=mask)
    assert batch.ok.all()
    np.testing.assert_array_equal(batch.dof, 3 * mask.sum(axis=1) - 7)
    _assert_equal_to_the_loop(batch, (src, tgt, cs, ct), mask)


def test_bad_problems_fail_alone_with_their_reason() -> None:
    src, tgt, cs, ct = regional_batch(np.random.default_rng(4), 6, 8)
    src[1, 2, 0] = np.nan
    cs[2, 5] = -cs[2, 5]  # not a covariance
    mask = np.ones((6, 8), dtype=bool)
    mask[3, 2:] = False  # two stations left
    src[4] = src[4, :1] + np.linspace(0, 1e4, 8)[:, None] * [1.0, 2.0, 3.0]  # collinear
    given = [a.copy() for a in (src, tgt, cs, ct)]
    batch = estimate_similarity_batch(src, tgt, cs, ct, mask=mask)
    for a, b in zip(given, (src, tgt, cs, ct), strict=True):
        np.testing.assert_array_equal(a, b)  # the inputs are left as they were
    assert batch.errors[0] is None and batch.errors[5] is None
    assert "NaN" in batch.errors[1]
    assert "source covariance of station 5 is not positive semi-definite" in batch.errors[2]
    assert "at least 3 stations" in batch.errors[3]
    assert "collinear" in batch.errors[4]
    assert list(batch.ok) == [True, False, False, False, False, True]
    _assert_equal_to_the_loop(batch, (src, tgt, cs, ct), mask)


def test_unsupported_options_are_refused() -> None:
    args = regional_batch(np.random.default_rng(5), 2, 5)
    for options in (
        EstimationOptions(method="gauss_helmert_full"),
        EstimationOptions(conditioning=False),
        EstimationOptions(centre=(0.0, 0.0, 0.0)),
    ):
        with pytest.raises(OptionError, match="estimate_similarity_batch"):
            estimate_similarity_batch(*args, options=options)


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    B=st.integers(1, 6),
    n=st.integers(3, 9),
    degenerate=st.integers(0, 5),
)
def test_random_problems_with_one_degenerate(seed: int, B: int, n: int, degenerate: int) -> None:
    """Random problems equal the loop; a degenerate one (coincident stations) errors alone."""
    rng = np.random.default_rng(seed)
    src, tgt, cs, ct = regional_batch(rng, B, n)
    bad = degenerate % B
    src[bad] = src[bad, :1]
    batch = estimate_similarity_batch(src, tgt, cs, ct)
    assert batch.errors[bad] is not None
    assert sum(e is not None for e in batch.errors) == 1
    _assert_equal_to_the_loop(batch, (src, tgt, cs, ct))


def test_chunks_give_the_one_pass_result(monkeypatch) -> None:
    """A batch larger than one vectorised pass is cut into chunks; the result is the same."""
    import geodesy.similarity.batch as batch_module

    args = regional_batch(np.random.default_rng(7), 9, 6)
    whole = estimate_similarity_batch(*args)
    monkeypatch.setattr(batch_module, "CHUNK_STATIONS", 12)  # 2 problems per pass
    cut = estimate_similarity_batch(*args)
    for field in ("parameters", "covariance", "cost", "iterations", "dof", "converged"):
        np.testing.assert_array_equal(getattr(cut, field), getattr(whole, field))
    assert cut.errors == whole.errors


def test_estimate_pairs_keeps_the_order_of_mixed_pairs() -> None:
    """Block pairs go into one batch, a pair with correlated covariances and a failing one
    are estimated singly; every row is that pair's own estimate, in the pairs' order."""
    from geodesy.pairing import estimate_pairs, pair_epochs
    from geodesy.stations import StationSet

    src, tgt, cs, _ = regional_batch(np.random.default_rng(8), 4, 6)
    src[3] = src[3, :1] + np.linspace(0, 1e4, 6)[:, None] * [1.0, 2.0, 3.0]  # collinear
    ids = tuple(f"P{k}" for k in range(6))

    def pair(b: int, full: bool = False):
        cov = cs[b]
        dense = None
        if full:
            dense = np.kron(np.eye(6), np.eye(3)) * 1e-5 + 2e-6  # correlated stations
            cov = np.array([dense[3 * k : 3 * k + 3, 3 * k : 3 * k + 3] for k in range(6)])
        sets = [StationSet(ids, x, cov, np.full(6, 2020.0), dense) for x in (src[b], tgt[b])]
        return pair_epochs(*sets)

    pairs = [pair(0), pair(1, full=True), pair(2), pair(3)]
    out = estimate_pairs(pairs)
    assert out.errors[3] is not None and "collinear" in out.errors[3]
    for b in range(3):
        ref = pairs[b].estimate()
        assert out.errors[b] is None
        np.testing.assert_allclose(out.parameters[b], ref.parameters, rtol=1e-12, atol=1e-12)
