"""Station states against warning/alarm levels, and velocities (geodesy.monitoring)."""

from __future__ import annotations

import numpy as np
import pytest

from geodesy import analyze_deformation
from geodesy.exceptions import InputShapeError, OptionError
from geodesy.monitoring import Thresholds, linear_trend, station_states
from tests.networks import make_network, perturb

LEVELS = Thresholds(
    horizontal_warning_mm=10.0,
    horizontal_alarm_mm=20.0,
    vertical_warning_mm=15.0,
    vertical_alarm_mm=30.0,
)


@pytest.mark.parametrize(
    ("displacement_mm", "significant", "state"),
    [
        ((3.0, 4.0, 0.0), False, "ok"),
        ((30.0, 0.0, 0.0), False, "ok"),  # over a level but not significant
        ((3.0, 4.0, 0.0), True, "moved"),  # 5 mm horizontal
        ((6.0, 8.0, 0.0), True, "warning"),  # exactly 10 mm: at the level counts
        ((0.0, 0.0, -16.0), True, "warning"),  # vertical, either sign
        ((12.0, 16.0, 0.0), True, "alarm"),  # 20 mm
        ((1.0, 1.0, 31.0), True, "alarm"),
        ((15.0, 0.0, 31.0), True, "alarm"),  # the worse of the two
    ],
)
def test_state_rules(displacement_mm, significant: bool, state: str) -> None:
    assert LEVELS.classify([displacement_mm], [significant]) == (state,)


def test_levels_are_checked() -> None:
    with pytest.raises(OptionError, match="horizontal levels need 0 < warning <= alarm"):
        Thresholds(20.0, 10.0, 15.0, 30.0)
    with pytest.raises(OptionError, match="vertical"):
        Thresholds(10.0, 20.0, float("nan"), 30.0)
    with pytest.raises(InputShapeError, match=r"expected displacements \(2, 3\)"):
        LEVELS.classify(np.zeros((3, 3)), [True, False])


def test_states_of_an_analysis_name_the_moved_station() -> None:
    rng = np.random.default_rng(1212)
    net = make_network(rng, n=12, sigma_m=2e-3, anisotropy=2.0)
    src = perturb(rng, net.source_true, net.source_cov)
    tgt = perturb(rng, net.target_true, net.target_cov)
    east = np.array([-np.sin(0.3), np.cos(0.3), 0.0])  # any horizontal-ish direction
    tgt[4] += 0.05 * east / np.linalg.norm(east)
    ids = [f"P{k:02d}" for k in range(12)]
    result = analyze_deformation(src, tgt, net.source_cov, net.target_cov, ids=ids)
    states = {s.id: s for s in station_states(result, LEVELS)}
    assert "P04" in result.moved_ids
    assert states["P04"].state in ("warning", "alarm")
    for rec in result.stations:  # the rule, station by station
        s = states[rec.id]
        assert (s.state == "ok") == (not rec.significant)
        np.testing.assert_allclose(s.displacement_mm, 1e3 * rec.motion_enu_m, rtol=1e-15)


def test_trend_recovers_a_velocity_with_honest_sigma() -> None:
    """Monte Carlo (seeded): 400 series of 60 daily epochs, 2 mm / 5 mm noise."""
    rng = np.random.default_rng(7)
    t = 2024.0 + np.arange(60) / 365.25
    velocity = np.array([550.0, -120.0, 30.0])  # mm/yr (1.5 mm/day east)
    sigma = np.array([2.0, 2.0, 5.0])
    slopes, predicted = [], []
    for _ in range(400):
        y = np.outer(t - t[0], velocity) + rng.normal(size=(60, 3)) * sigma
        tr = linear_trend(t, y, np.broadcast_to(sigma, (60, 3)))
        slopes.append(tr.velocity_mm_per_yr)
        predicted.append(tr.sigma_mm_per_yr)
    slopes, predicted = np.array(slopes), np.array(predicted)
    ratio = slopes.std(axis=0) / predicted.mean(axis=0)
    assert np.all((ratio > 0.9) & (ratio < 1.1)), ratio
    bias = np.abs(slopes.mean(axis=0) - velocity) / (slopes.std(axis=0) / np.sqrt(400))
    assert np.all(bias < 3.5), bias


def test_trend_sigma_grows_with_unexplained_scatter() -> None:
    rng = np.random.default_rng(3)
    t = np.linspace(2020.0, 2021.0, 50)
    y = rng.normal(scale=10.0, size=(50, 3))  # ten times the stated sigma of 1 mm
    tr = linear_trend(t, y, np.ones((50, 3)))
    formal = linear_trend(t, np.zeros((50, 3)), np.ones((50, 3))).sigma_mm_per_yr
    assert np.all(tr.sigma_mm_per_yr > 5 * formal)
    assert tr.epochs == 50 and tr.span_yr == pytest.approx(1.0)
    with pytest.raises(InputShapeError, match="need 3 epochs"):
        linear_trend(t[:2], y[:2], np.ones((2, 3)))
    with pytest.raises(InputShapeError, match="sigmas > 0"):
        linear_trend(t, y, np.zeros((50, 3)))


def test_motion_of_a_stable_station_is_its_prediction_from_the_others() -> None:
    """The deletion residual V Q^+ e equals the fit without the station, predicted."""
    from geodesy import estimate_similarity
    from geodesy.frames import local_axes

    rng = np.random.default_rng(77)
    net = make_network(rng, n=10, sigma_m=2e-3, anisotropy=3.0)
    src = perturb(rng, net.source_true, net.source_cov)
    tgt = perturb(rng, net.target_true, net.target_cov)
    result = analyze_deformation(src, tgt, net.source_cov, net.target_cov, detection="none")
    enu, _ = local_axes(src)
    for k in (0, 4, 9):
        others = np.arange(10) != k
        fit = estimate_similarity(
            src[others], tgt[others], net.source_cov[others], net.target_cov[others]
        )
        predicted = enu[k] @ (tgt[k] - fit.transform(src[k]))
        rec = result.stations[k]
        # the refit is nonlinear, the deletion residual its linearisation: they agree to
        # second order (2 nm for these 5-15 mm motions)
        np.testing.assert_allclose(rec.motion_enu_m, predicted, atol=1e-8)
        S = fit.scale * fit.rotation_matrix
        V = S @ net.source_cov[k] @ S.T + net.target_cov[k]
        pred_cov = enu[k] @ (V + fit.transform_covariance(src[k : k + 1])[0]) @ enu[k].T
        # compared in units of sigma_i sigma_j (the two fits' S differ at the 1e-6 level)
        scale = np.sqrt(np.outer(np.diag(pred_cov), np.diag(pred_cov)))
        assert np.abs(rec.motion_covariance_enu_m2 - pred_cov).max() < 1e-5 * scale.min()


def test_motion_is_the_residual_when_the_others_cannot_fit(istanbul) -> None:
    """Istanbul's stable set has 3 stations: without one, 2 cannot determine a similarity."""
    src, tgt = istanbul
    result = analyze_deformation(src.xyz, tgt.xyz, src.cov, tgt.cov, ids=src.ids)
    assert len(result.stable_ids) == 3
    for rec in result.stations:
        if rec.stable:
            np.testing.assert_array_equal(rec.motion_enu_m, rec.displacement_enu_m)
            np.testing.assert_array_equal(rec.motion_covariance_enu_m2, rec.covariance_enu_m2)
