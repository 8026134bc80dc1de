"""Per-station statistics: ENU against PROJ's topocentric frame, ellipses, distributions."""

from __future__ import annotations

import numpy as np
import pytest
from pyproj import Transformer
from scipy import stats

from geodesy import analyze_deformation
from geodesy.deformation.statistics import ELLIPSE_95_SCALE, global_test, horizontal_ellipses
from tests.networks import make_network, perturb

SIM_TRIALS = 300
SIM_SEED = 11


def _data(seed: int, n: int = 12, **kw):
    rng = np.random.default_rng(seed)
    net = make_network(rng, n=n, spread_m=3e3, sigma_m=3e-3, anisotropy=3.0, **kw)
    src = perturb(rng, net.source_true, net.source_cov)
    tgt = perturb(rng, net.target_true, net.target_cov)
    return net, src, tgt


def test_enu_displacements_match_proj_topocentric() -> None:
    """Independent ENU: PROJ's +proj=topocentric at each station, applied to r and r + d."""
    net, src, tgt = _data(1)
    r = analyze_deformation(src, tgt, net.source_cov, net.target_cov)
    for a, rec in enumerate(r.stations):
        x0, y0, z0 = (float(v) for v in src[a])
        topo = Transformer.from_pipeline(
            f"+proj=topocentric +ellps=GRS80 +X_0={x0!r} +Y_0={y0!r} +Z_0={z0!r}"
        )
        p = src[a] + rec.displacement_ecef_m
        e, n, u = topo.transform(p[0], p[1], p[2])
        np.testing.assert_allclose(rec.displacement_enu_m, [e, n, u], rtol=0, atol=1e-9)


def test_ellipses_are_the_eigenvalues_of_the_horizontal_covariance() -> None:
    rng = np.random.default_rng(2)
    A = rng.normal(size=(20, 3, 3))
    cov = A @ np.swapaxes(A, 1, 2) * 1e-6
    for c, ell in zip(cov, horizontal_ellipses(cov), strict=True):
        ev, _vec = np.linalg.eigh(c[:2, :2])
        assert ell.semi_major_m == pytest.approx(np.sqrt(ev[1]), rel=1e-12)
        assert ell.semi_minor_m == pytest.approx(np.sqrt(ev[0]), rel=1e-12)
        assert ell.semi_major_95_m == pytest.approx(ELLIPSE_95_SCALE * ell.semi_major_m)
        az = np.radians(ell.azimuth_deg)
        direction = np.array([np.sin(az), np.cos(az)])  # (east, north) of the major axis
        assert direction @ c[:2, :2] @ direction == pytest.approx(ev[1], rel=1e-10)
    assert pytest.approx(2.4477, abs=1e-4) == ELLIPSE_95_SCALE


def test_redundancy_numbers_sum_to_the_degrees_of_freedom() -> None:
    net, src, tgt = _data(3)
    r = analyze_deformation(src, tgt, net.source_cov, net.target_cov)
    fitted = [s for s in r.stations if s.stable]
    assert sum(s.redundancy_enu.sum() for s in fitted) == pytest.approx(r.similarity.dof, rel=1e-9)
    assert all(np.all((s.redundancy_enu > 0) & (s.redundancy_enu < 1)) for s in fitted)


def test_global_test_forms() -> None:
    chi = global_test(40.0, 29, alpha=0.05)
    assert chi.p_value == pytest.approx(stats.chi2.sf(40.0, 29))
    f = global_test(40.0, 29, variance_known=False, prior_variance=1.0, prior_dof=50)
    assert f.p_value == pytest.approx(stats.f.sf(40.0 / 29, 29, 50))
    assert f.distribution == "F(29, 50)"


@pytest.fixture(scope="module")
def null_simulation():
    """Many no-deformation epochs: the station statistics and decisions under H0."""
    rng = np.random.default_rng(SIM_SEED)
    net = make_network(rng, n=15, spread_m=3e3, sigma_m=3e-3, anisotropy=3.0)
    T, W, excluded_trials, excluded = [], [], 0, 0
    for _ in range(SIM_TRIALS):
        src = perturb(rng, net.source_true, net.source_cov)
        tgt = perturb(rng, net.target_true, net.target_cov)
        r = analyze_deformation(src, tgt, net.source_cov, net.target_cov)
        T += [s.statistic for s in r.stations if s.dof == 3]
        W += [w for s in r.stations for w in s.w_enu]
        excluded_trials += bool(r.moved_ids)
        excluded += len(r.moved_ids)
    return np.array(T), np.array(W), excluded_trials, excluded, len(net.source_true)


def test_station_statistic_follows_chi2_3_under_no_deformation(null_simulation) -> None:
    T, _, _, _, _ = null_simulation
    q95 = np.quantile(T, 0.95)
    assert q95 == pytest.approx(stats.chi2.ppf(0.95, 3), rel=0.05)  # 7.81
    assert T.mean() == pytest.approx(3.0, rel=0.05)


def test_w_tests_are_standard_normal_under_no_deformation(null_simulation) -> None:
    _, W, _, _, _ = null_simulation
    assert W.std() == pytest.approx(1.0, rel=0.05)
    assert np.quantile(np.abs(W), 0.95) == pytest.approx(1.96, rel=0.05)


def test_false_alarm_rate_of_the_detection(null_simulation) -> None:
    """A stable network is declared deformed in about alpha of the epochs (global test)."""
    _, _, excluded_trials, excluded, n = null_simulation
    rate = excluded_trials / SIM_TRIALS
    se = np.sqrt(0.05 * 0.95 / SIM_TRIALS)
    assert rate < 0.05 + 3 * se
    assert excluded / (SIM_TRIALS * n) < 0.01  # per station
