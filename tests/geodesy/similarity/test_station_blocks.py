"""The per-station (n, 3, 3) blocks of a result are computed when first read (issue 24:
an isotropic estimate of 100,000 stations spent two thirds of its time on them, and a
batch or a monitoring epoch never reads them), once, read-only, equal to their formulas."""

from __future__ import annotations

import numpy as np

from geodesy import estimate_similarity, packed
from geodesy.rotation import quaternion_derivative_matrices
from geodesy.similarity._design import Design
from geodesy.similarity._weights import block_normal


def test_the_blocks_are_computed_once_when_read(istanbul) -> None:
    s, t = istanbul
    r = estimate_similarity(s.xyz, t.xyz, s.cov, t.cov)
    assert "combined_covariance" not in vars(r) and "residual_covariance" not in vars(r)
    V, Q = r.combined_covariance, r.residual_covariance
    assert r.combined_covariance is V and r.residual_covariance is Q  # cached
    assert not V.flags.writeable and not Q.flags.writeable
    S = r.scale * r.rotation_matrix
    np.testing.assert_allclose(V, S @ s.cov @ S.T + t.cov, rtol=1e-12)
    # Q = V - A Sigma A^T: the fit takes variance out of every station, never adds it
    taken = np.linalg.eigvalsh(V - Q)
    assert np.all(taken >= -1e-12 * np.abs(V).max()) and np.all(np.trace(Q, axis1=1, axis2=2) > 0)


def test_block_normal_is_the_dense_normal_matrix_one_problem_or_a_batch() -> None:
    """A^T X A from the stations' moments equals the product with the dense (n, 3, 7)
    design, for one problem and for a stack of them (the batch's layout)."""
    rng = np.random.default_rng(5)
    q = rng.normal(size=(3, 4))
    points = rng.normal(size=(3, 9, 3))
    G = rng.normal(size=(3, 9, 3, 3))
    X = G @ np.swapaxes(G, -1, -2)
    design = Design.of(quaternion_derivative_matrices(q), points)
    A = design.dense().reshape(3, -1, 7)
    # block-diagonal X applied to the dense design, problem by problem
    XA = (X @ design.dense()).reshape(3, -1, 7)
    expected = np.swapaxes(A, 1, 2) @ XA
    batch = block_normal(packed.pack(X), design)
    np.testing.assert_allclose(batch, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())
    for b in range(3):
        one = Design.of(quaternion_derivative_matrices(q[b]), points[b])
        single = block_normal(packed.pack(X[b]), one)
        np.testing.assert_allclose(
            single, expected[b], rtol=1e-12, atol=1e-12 * np.abs(expected).max()
        )
        u = rng.normal(size=(9, 3))
        np.testing.assert_allclose(one.transpose_apply(u), A[b].T @ u.reshape(-1), rtol=1e-12)
        delta = rng.normal(size=7)
        np.testing.assert_allclose(one.apply(delta).reshape(-1), A[b] @ delta, rtol=1e-12)
