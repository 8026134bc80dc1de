"""The real pair of weekly SINEX solutions (data/sinex/, 1996-03 and 1996-12): the decision.

The README's section "Full covariance" gives these numbers in its tables
(``experiments/sinex_pair.py`` prints them); these tests pin the decisions, check the
2J of the full-covariance fit against an independent minimisation, and check the
motion the analysis finds against the plates' relative motion.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

from experiments.sinex_pair import expected_enu_mm, pair
from geodesy import AnalysisOptions
from geodesy.rotation import scale_rotation_matrix

STABLE_EURASIA = ("METS", "BRUS", "KOSG", "GRAZ", "HERS", "MADR", "ONSA", "POTS", "WETT", "ZWEN")


def _s_minus_identity(dq: np.ndarray) -> np.ndarray:
    """``S - I`` of the quaternion ``(1 + dq0, dq1, dq2, dq3)`` written out (seed eq. 3),
    never as ``I + small - I``: at ECEF scale that would cost 1e-10 m in ``e``."""
    a, b, c, d = dq
    q0 = 1 + a
    return np.array(
        [
            [2 * a + a * a + b * b - c * c - d * d, 2 * (b * c - q0 * d), 2 * (b * d + q0 * c)],
            [2 * (b * c + q0 * d), 2 * a + a * a - b * b + c * c - d * d, 2 * (c * d - q0 * b)],
            [2 * (b * d - q0 * c), 2 * (c * d + q0 * b), 2 * a + a * a - b * b - c * c + d * d],
        ]
    )


def _brute_force(p, start: np.ndarray) -> tuple[np.ndarray, float]:
    """Minimise ``1/2 e^T V^-1 e`` by least squares on ``L^-1 e``, ``L`` the Cholesky factor
    of ``V(S)`` recomputed at every ``S``; ``e = (r' - r) - (S - I) r - t``."""
    src, tgt = p.source, p.target
    d = tgt.xyz - src.xyz  # exact: the coordinates share their leading digits
    n = len(src)

    def whitened(x: np.ndarray) -> np.ndarray:
        SmI = _s_minus_identity(x[:4])
        St = np.kron(np.eye(n), SmI + np.eye(3))
        V = St @ src.full_cov @ St.T + tgt.full_cov
        e = (d - src.xyz @ SmI.T - x[4:]).reshape(-1)
        return scipy.linalg.solve_triangular(np.linalg.cholesky(V), e, lower=True)

    fit = scipy.optimize.least_squares(
        whitened, start, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15, x_scale="jac"
    )
    return fit.x, 0.5 * float(fit.fun @ fit.fun)


def test_s_minus_identity_is_the_rotation_convention() -> None:
    dq = np.array([1e-9, 2e-8, -3e-8, 5e-9])
    S = scale_rotation_matrix(np.array([1 + dq[0], *dq[1:]]))
    np.testing.assert_allclose(
        _s_minus_identity(dq) + np.eye(3), S, rtol=0, atol=3e-16
    )  # I + (S - I) rounds to 1 ulp


@pytest.fixture(scope="module")
def as_read():
    return pair("keep")


@pytest.fixture(scope="module")
def free():
    return pair("remove")


def test_the_pair() -> None:
    p = pair("keep")
    assert len(p.source) == 13 and p.source.ids[0] == "ANKR"
    assert p.target.full_cov is not None and p.target.full_cov.shape == (39, 39)
    assert float(np.mean(p.target.epochs - p.source.epochs)) == pytest.approx(259 / 366, abs=1e-6)


def test_as_read_no_network_is_congruent(as_read) -> None:
    """Formal covariances: 2J of all 13 stations is hundreds of times its dof."""
    full = as_read.analyze(AnalysisOptions(detection="none"))
    blocks = as_read.analyze(AnalysisOptions(detection="none", covariance="blocks"))
    assert full.global_test.statistic == pytest.approx(18632.368, rel=1e-7)
    assert blocks.global_test.statistic == pytest.approx(13242.70, rel=1e-6)
    # the full-covariance J is the minimum an independent least squares finds
    fit = full.similarity
    start = np.concatenate([fit.quaternion_increment, fit.translation]) * (1 + 1e-4)
    x, cost = _brute_force(as_read, start)
    assert fit.cost == pytest.approx(cost, rel=1e-12)
    np.testing.assert_allclose(fit.quaternion_increment, x[:4], rtol=0, atol=1e-15)
    np.testing.assert_allclose(fit.translation, x[4:], rtol=0, atol=1e-8)
    # exclusion ends at the three stations it cannot go below, in both models
    for covariance, decided in (("full", False), ("blocks", True)):
        r = as_read.analyze(AnalysisOptions(covariance=covariance))
        assert r.stable_ids == ("METS", "BRUS", "POTS") and r.decided is decided
        assert r.global_test.dof == 2
    # the datum stations, held at 0.1 mm to a-priori values the two files do not share
    r = as_read.analyze(AnalysisOptions())
    for sid in ("KOSG", "MADR", "WETT"):
        assert r.station(sid).moved and r.station(sid).statistic > 500


def test_constraints_removed_blocks_find_anatolia_and_north_america(free) -> None:
    for detection in ("exclusion", "combinatorial"):
        r = free.analyze(AnalysisOptions(covariance="blocks", detection=detection))
        assert r.decided and r.moved_ids == ("ANKR", "REYK")
        assert r.global_test.dof == 26
        assert r.global_test.statistic == pytest.approx(38.4275, rel=1e-4)
    robust = free.analyze(AnalysisOptions(covariance="blocks", detection="robust"))
    assert robust.moved_ids == ("ANKR", "HERS") and not robust.decided


def test_constraints_removed_full_covariance_is_still_formal(free) -> None:
    """After the similarity the full matrices leave sub-mm relative sigmas: 2J/dof ~ 470."""
    r = free.analyze(AnalysisOptions(detection="none"))
    assert r.global_test.statistic == pytest.approx(14924.3, rel=1e-5)
    ex = free.analyze(AnalysisOptions())
    assert not ex.decided and len(ex.moved_ids) == 10
    horizontal_sigma_mm = np.array([ex.station(s).motion_sigma_enu_m[:2] for s in ex.stable_ids])
    assert horizontal_sigma_mm.max() * 1e3 < 0.7


def test_the_motion_found_is_the_plates(free) -> None:
    """REYK moves with North America relative to Eurasia (ITRF2014-PMM), ANKR westward
    with Anatolia; the stations of stable Eurasia stay within 3 sigma of zero."""
    r = free.analyze(AnalysisOptions(covariance="blocks"))
    expected = expected_enu_mm(free)
    assert expected["REYK"][0] == pytest.approx(-11.2, abs=0.1)  # E, mm in 0.71 years
    reyk = r.station("REYK")
    z = (reyk.motion_enu_m[:2] * 1e3 - expected["REYK"][:2]) / (reyk.motion_sigma_enu_m[:2] * 1e3)
    assert np.all(np.abs(z) < 2.5)
    ankr = r.station("ANKR")
    assert ankr.motion_enu_m[0] < -3 * ankr.motion_sigma_enu_m[0]  # westward
    for sid in STABLE_EURASIA:
        s = r.station(sid)
        assert np.all(np.abs(s.motion_enu_m[:2]) < 3 * s.motion_sigma_enu_m[:2]), sid
