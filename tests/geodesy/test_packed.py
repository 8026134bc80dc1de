"""The packed-row kernels (geodesy.packed) against dense numpy linear algebra."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from geodesy import packed


def _spd(rng: np.random.Generator, n: int, scale: float) -> np.ndarray:
    A = rng.normal(size=(n, 3, 3))
    return scale * (A @ np.swapaxes(A, 1, 2) + 0.1 * np.eye(3))


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), log_scale=st.floats(-30, 20))
def test_round_trip_congruence_and_inverse_equal_dense_algebra(seed: int, log_scale: float):
    rng = np.random.default_rng(seed)
    X = _spd(rng, 7, 10.0**log_scale)
    rows = packed.pack(X)
    assert rows.shape == (6, 7) and rows.flags["C_CONTIGUOUS"]
    np.testing.assert_array_equal(packed.unpack(rows), X)
    S = rng.normal(size=(3, 3))
    np.testing.assert_allclose(
        packed.unpack(packed.congruence_matrix(S) @ rows),
        S @ X @ S.T,
        rtol=1e-12,
        atol=1e-12 * np.abs(S @ X @ S.T).max(),
    )
    inv, bad = packed.inverse(rows)
    assert not bad.any()
    np.testing.assert_allclose(packed.unpack(inv), np.linalg.inv(X), rtol=1e-8)
    x = rng.normal(size=(7, 3))
    np.testing.assert_allclose(packed.times_vectors(rows, x), np.einsum("nij,nj->ni", X, x))
    np.testing.assert_allclose(
        packed.unpack(packed.outer_products(x)), np.einsum("ni,nj->nij", x, x)
    )


def test_inverse_and_minors_flag_what_is_not_positive_definite() -> None:
    rng = np.random.default_rng(3)
    X = _spd(rng, 5, 1e-6)
    X[1] = np.diag([1e-6, 1e-6, -1e-9])  # indefinite
    X[2] = 0.0  # zero: semi-definite, not definite
    X[3] = np.outer([1.0, 2.0, 3.0], [1.0, 2.0, 3.0]) * 1e-6  # rank one: semi-definite
    rows = packed.pack(X)
    _, bad = packed.inverse(rows)
    assert bad.tolist() == [False, True, True, True, False]
    psd = packed.leading_minors_ok(rows, 1e-12)
    eig_ok = np.linalg.eigvalsh(X)[:, 0] >= -1e-12 * np.abs(X).max(axis=(1, 2))
    assert psd.tolist() == eig_ok.tolist() == [True, False, True, True, True]


def test_the_kernels_take_a_leading_batch_axis() -> None:
    """Rows (6, B, n) and one S per problem (B, 3, 3), as the batch estimator holds them:
    every kernel equals the dense algebra of each problem, and the single problem's
    result bit for bit (the batch and the loop must round alike)."""
    rng = np.random.default_rng(11)
    X = np.stack([_spd(rng, 6, 1e-4) for _ in range(4)])  # (B, n, 3, 3)
    S = rng.normal(size=(4, 3, 3))
    x = rng.normal(size=(4, 6, 3))
    rows = packed.pack(X)
    assert rows.shape == (6, 4, 6)
    sxs = packed.congruence(S, rows)
    np.testing.assert_allclose(
        packed.unpack(sxs), S[:, None] @ X @ np.swapaxes(S, 1, 2)[:, None], rtol=1e-12
    )
    Xx = packed.times_vectors(rows, x)
    np.testing.assert_allclose(Xx, np.einsum("bnij,bnj->bni", X, x), rtol=1e-12)
    np.testing.assert_allclose(
        packed.unpack(packed.outer_products(x)), np.einsum("bni,bnj->bnij", x, x)
    )
    for b in range(4):
        np.testing.assert_array_equal(sxs[:, b], packed.congruence(S[b], rows[:, b]))
        np.testing.assert_array_equal(Xx[b], packed.times_vectors(rows[:, b], x[b]))


def test_moveaxis_is_numpys() -> None:
    rng = np.random.default_rng(4)
    for shape in [(3,), (3, 4), (2, 3, 4), (6, 5, 4, 3)]:
        a = rng.normal(size=shape)
        for source in range(-a.ndim, a.ndim):
            for destination in range(-a.ndim, a.ndim):
                moved = packed.moveaxis(a, source, destination)
                expected = np.moveaxis(a, source, destination)
                assert moved.shape == expected.shape and np.array_equal(moved, expected)
                assert np.shares_memory(moved, a)  # a view, as numpy's
