"""The deformation analysis with full covariances: the block result through the full path,
and the station statistics against dense linear algebra written out here."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from geodesy import analyze_deformation
from geodesy.covariance import block_diagonal, blocks_of


def _network(seed: int, n: int = 10, moved: int | None = 4, jump_m: float = 0.03):
    """A local network with correlated epochs (common mode + random dense term), one
    station moved by ``jump_m`` (m)."""
    rng = np.random.default_rng(seed)
    src = rng.uniform(-2e3, 2e3, (n, 3))
    R = Rotation.from_rotvec([1e-6, -2e-6, 5e-7]).as_matrix()
    tgt = (1 + 3e-6) * src @ R.T + [0.02, -0.01, 0.005]
    covs = []
    for _ in range(2):
        G = rng.normal(size=(3 * n, 3 * n)) / np.sqrt(3 * n)
        cov = 4e-6 * (0.3 * G @ G.T + np.eye(3 * n))
        cov += np.kron(np.full((n, n), 9e-6), np.eye(3))  # common mode, 3 mm
        covs.append(cov)
    noise = [np.linalg.cholesky(c) @ rng.normal(size=3 * n) for c in covs]
    src = src + noise[0].reshape(n, 3)
    tgt = tgt + noise[1].reshape(n, 3)
    if moved is not None:
        tgt[moved] += jump_m * np.array([0.6, 0.8, 0.0])
    return src, tgt, covs[0], covs[1]


def test_block_diagonal_full_input_gives_the_block_analysis() -> None:
    src, tgt, Vs, Vt = _network(1)
    bs, bt = blocks_of(Vs), blocks_of(Vt)
    a = analyze_deformation(src, tgt, bs, bt, alpha=0.01)
    b = analyze_deformation(src, tgt, block_diagonal(bs), block_diagonal(bt), alpha=0.01)
    assert a.similarity.covariance_model == "blocks" and b.similarity.covariance_model == "full"
    assert a.moved_ids == b.moved_ids and a.history == b.history
    for ra, rb in zip(a.stations, b.stations, strict=True):
        assert rb.p_value == pytest.approx(ra.p_value, rel=1e-9, abs=1e-300)
        for field in ("displacement_enu_m", "w_enu", "mdb_enu_m", "motion_enu_m"):
            np.testing.assert_allclose(getattr(rb, field), getattr(ra, field), rtol=1e-8)
        np.testing.assert_allclose(rb.redundancy_enu, ra.redundancy_enu, rtol=1e-8)
        np.testing.assert_allclose(rb.covariance_enu_m2, ra.covariance_enu_m2, rtol=1e-8)


def test_station_statistics_equal_dense_linear_algebra() -> None:
    """w-tests, redundancy and the moved station's conditional displacement, from the
    linearised model with explicit dense inverses (not the analysis's code)."""
    src, tgt, Vs, Vt = _network(2, moved=4, jump_m=0.05)
    res = analyze_deformation(src, tgt, Vs, Vt, alpha=0.001)
    assert res.moved_ids == ("4",) and res.similarity.covariance_model == "full"
    fit = res.similarity
    n = src.shape[0]
    S = fit.scale * fit.rotation_matrix
    St = np.kron(np.eye(n), S)
    V = St @ Vs @ St.T + Vt  # m^2, all stations
    stable = np.array([r.stable for r in res.stations])
    f = np.flatnonzero(np.repeat(stable, 3))
    o = np.flatnonzero(np.repeat(~stable, 3))
    # the design of seed eq. 16 at the ML true positions in the fit, at the data outside
    points = src.copy()
    points[stable] = fit.source_adjusted
    A = fit.transform_jacobian(points).reshape(3 * n, 7)
    P = np.linalg.inv(V[np.ix_(f, f)])
    Af = A[f]
    C = np.linalg.inv(Af.T @ P @ Af)
    np.testing.assert_allclose(C, fit.theta_covariance, rtol=1e-6)
    e = (tgt - fit.transform(src)).reshape(-1)
    Qe = V[np.ix_(f, f)] - Af @ C @ Af.T
    enu = {r.id: r for r in res.stations}
    # the local axes of the analysis: rows E, N, U of each station's rotation
    from geodesy.frames import local_axes

    rot, _ = local_axes(src)
    for k, a in enumerate(np.flatnonzero(stable)):
        rows = slice(3 * k, 3 * k + 3)
        for c in range(3):
            h = np.zeros(f.size)
            h[rows] = rot[a][c]
            w = h @ P @ e[f] / np.sqrt(h @ P @ Qe @ P @ h)
            assert enu[str(a)].w_enu[c] == pytest.approx(w, rel=1e-6)
        R = (Qe @ P)[rows, rows]
        np.testing.assert_allclose(
            enu[str(a)].redundancy_enu, np.diag(rot[a] @ R @ rot[a].T), rtol=1e-6
        )
    # the moved station: a free bias at it in the generalised least squares of all
    # stations (the bias absorbs its equations; the fit stays that of the others)
    H = np.zeros((3 * n, 3))
    H[o] = np.eye(3)
    X = np.hstack([A, H])
    Vinv = np.linalg.inv(V)
    N = X.T @ Vinv @ X
    e_all = (tgt - fit.transform(src)).reshape(-1)
    sol = np.linalg.solve(N, X.T @ Vinv @ e_all)
    cov_bias = np.linalg.inv(N)[7:, 7:]
    moved = enu["4"]
    np.testing.assert_allclose(moved.displacement_ecef_m, sol[7:], rtol=0, atol=1e-7)
    np.testing.assert_allclose(
        moved.covariance_enu_m2, rot[4] @ cov_bias @ rot[4].T, rtol=1e-6, atol=1e-12
    )


def test_correlations_change_the_decision_quantities() -> None:
    src, tgt, Vs, Vt = _network(3)
    full = analyze_deformation(src, tgt, Vs, Vt, alpha=0.01)
    blocks = analyze_deformation(src, tgt, Vs, Vt, alpha=0.01, covariance="blocks")
    assert full.similarity.covariance_model == "full"
    assert blocks.similarity.covariance_model == "blocks"
    assert full.global_test.statistic != pytest.approx(blocks.global_test.statistic, rel=1e-3)
