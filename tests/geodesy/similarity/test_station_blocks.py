"""The per-station (n, 3, 3) blocks of a result are computed when first read (issue 24:
an isotropic estimate of 100,000 stations spent two thirds of its time on them, and a
batch or a monitoring epoch never reads them), once, read-only, equal to their formulas."""

from __future__ import annotations

import numpy as np

from geodesy import estimate_similarity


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
