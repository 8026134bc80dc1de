"""Trajectory fits: a known trajectory recovered, predictions, errors, and seeded Monte Carlo
coverage of the velocity interval with time-correlated noise."""

from __future__ import annotations

import datetime as dt

import numpy as np
import pytest
import scipy.stats

from geodesy import InputShapeError, OptionError
from geodesy.epochs import decimal_year
from geodesy.timeseries import (
    Postseismic,
    TimeSeries,
    fit_trajectory,
    maximise,
    midas_velocity,
    screen_outliers,
)
from geodesy.timeseries.noise import NoiseSimulator
from geodesy.timeseries.toeplitz import DAY_YR


def _noon(start: str, days: np.ndarray) -> np.ndarray:
    """Decimal years of calendar days ``days`` after ``start`` at 12:00 (as the readers do)."""
    first = dt.date.fromisoformat(start)
    return np.array(
        [
            decimal_year(dt.datetime.combine(first + dt.timedelta(days=int(d)), dt.time(12)))
            for d in days
        ]
    )


def _series(t: np.ndarray, enu: np.ndarray, sigma_m: float = 1e-3) -> TimeSeries:
    cov = np.broadcast_to(np.eye(3) * sigma_m**2, (len(t), 3, 3)).copy()
    return TimeSeries("SYN1", t, enu, cov)


def _truth(t: np.ndarray) -> np.ndarray:
    dt = t - 2015.0
    e = 0.002 + 0.012 * dt + 0.003 * np.sin(2 * np.pi * dt) + 0.010 * (t >= 2016.3)
    n = (
        -0.004
        + 0.020 * dt
        + 0.001 * np.cos(4 * np.pi * dt)
        + 0.015 * np.log1p(np.clip(t - 2017.2, 0, None) / 0.1)
    )
    u = 0.001 - 0.003 * dt + 0.006 * np.cos(2 * np.pi * dt)
    return np.column_stack([e, n, u])


def test_a_known_trajectory_is_recovered_and_predicted() -> None:
    rng = np.random.default_rng(1)
    days = np.sort(rng.choice(np.arange(2000), 1800, replace=False))
    t = _noon("2013-01-01", days)
    s = _series(t, _truth(t))
    fit = fit_trajectory(
        s,
        noise="white",
        steps=["2016-04-20"],
        postseismic=[Postseismic(2017.2, 0.1, "log")],
        reference_epoch=2015.0,
    )
    np.testing.assert_allclose(fit.velocity_mm_per_yr, [12.0, 20.0, -3.0], atol=1e-9)
    names = fit.components[0].names
    assert names[:2] == ("position_m", "velocity_m_per_yr") and names[-1].startswith(
        "log_2017.2000"
    )
    np.testing.assert_allclose(
        fit.components[0].parameters[names.index("sin_1yr_m")], 0.003, atol=1e-10
    )
    future = np.array([2018.0, 2019.5])
    pos, cov = fit.predict(future)
    np.testing.assert_allclose(pos, _truth(future) - 0.0, atol=1e-8)
    assert cov.shape == (2, 3, 3) and np.all(np.diagonal(cov, axis1=1, axis2=2) >= 0)
    # the epoch parsing of predict: ISO dates too
    np.testing.assert_allclose(fit.predict(["2018-01-01"])[0], fit.predict([2018.0])[0])


def test_errors() -> None:
    t = 2020.0 + np.arange(5) * DAY_YR
    with pytest.raises(InputShapeError, match="SYN1 has 5 records; at least 10"):
        fit_trajectory(_series(t, np.zeros((5, 3))))
    t = 2020.0 + np.arange(100) * DAY_YR
    with pytest.raises(OptionError, match="noise: expected one of"):
        fit_trajectory(_series(t, np.zeros((100, 3))), noise="flicker")  # type: ignore[arg-type]
    with pytest.raises(InputShapeError, match="not determined"):
        fit_trajectory(_series(t, np.zeros((100, 3))), steps=[2030.0], noise="white")
    with pytest.raises(InputShapeError, match="pairs of records one year apart"):
        midas_velocity(_series(t, np.zeros((100, 3))))


def test_monte_carlo_coverage_with_flicker_noise() -> None:
    """40 seeded 4-year daily series, flicker 3 mm/yr^0.25 + 1.5 mm white, 5 % gaps.

    The flicker+white interval covers the true velocity about 95 % of the time; the white
    interval far less (its sigma is several times too small); MIDAS is reported."""
    rng = np.random.default_rng(2026)
    n_days = 4 * 365
    sim = NoiseSimulator.of(-1.0, 3e-3, 1.5e-3, n_days)
    covered = {"flicker+white": 0, "white": 0, "midas": 0}
    ratios = []
    trials = 40
    for _ in range(trials):
        picked = rng.choice(np.arange(1, n_days + 1), int(0.95 * n_days), replace=False)
        days = np.concatenate([[0], np.sort(picked)])
        t = _noon("2010-01-01", days)
        y = 0.005 * (t - 2012.0) + sim.draw(rng, days)
        s = _series(t, np.column_stack([y, y, y]), sigma_m=1.5e-3)
        sigmas = {}
        for model in ("flicker+white", "white"):
            f = fit_trajectory(s, noise=model, periods_yr=())
            v, sigmas[model] = f.velocity_mm_per_yr[0], f.velocity_sigma_mm_per_yr[0]
            covered[model] += abs(v - 5.0) <= 1.96 * sigmas[model]
        ratios.append(sigmas["flicker+white"] / sigmas["white"])
        m = midas_velocity(s)
        covered["midas"] += (
            abs(m.velocity_mm_per_yr[0] - 5.0) <= 1.96 * m.velocity_sigma_mm_per_yr[0]
        )
    rate = {k: v / trials for k, v in covered.items()}
    assert rate["flicker+white"] >= 0.85, rate
    assert rate["white"] < 0.6, rate
    assert np.median(ratios) > 3  # the white sigma is several times too small


def test_outliers_are_screened_and_noted() -> None:
    rng = np.random.default_rng(9)
    days = np.arange(800)
    t = _noon("2018-01-01", days)
    enu = _truth(t) + rng.normal(scale=2e-3, size=(800, 3))
    wild = np.array([17, 230, 231, 500, 799])
    enu[wild, rng.integers(0, 3, size=5)] += 0.05
    s = screen_outliers(_series(t, enu))
    assert len(s) == 795 and not np.isin(t[wild], s.epochs).any()
    assert (
        s.notes[-1]
        == "SYN1: 5 of 800 records removed as outliers (residual beyond 3 IQR; the first at line 18)."
    )
    clean = _series(t, _truth(t) + rng.normal(scale=2e-3, size=(800, 3)))
    assert screen_outliers(clean) is clean


def _quadratic(H: np.ndarray, top: np.ndarray, calls: list[np.ndarray]):
    def f(x: np.ndarray) -> float:
        calls.append(x)
        d = x - top
        return float(0.5 * d @ H @ d)

    return f


def test_the_search_follows_a_ridge_and_ends_with_its_curvature() -> None:
    """A concave quadratic with correlation 0.98 between its two parameters (what the
    index and the share of the power law look like): the maximum from afar, in few
    evaluations, and the curvature there is the true one."""
    H = np.array([[-435.0, 134.5], [134.5, -43.0]])
    top = np.array([-0.7, -0.4])
    calls: list[np.ndarray] = []
    f = _quadratic(H, top, calls)
    axes = (maximise.INDEX_AXIS, maximise.SHARE_AXIS)
    x, fx, g = maximise.maximise(f, np.array([-1.0, -1.0]), axes)
    np.testing.assert_allclose(x, top, atol=2e-3)
    assert len(calls) <= 12
    np.testing.assert_allclose(maximise.curvature(f, x, fx, g, axes), H, rtol=1e-6)


def test_the_search_stops_at_the_box() -> None:
    """A maximum beyond the largest index: the search ends at the bound (less its
    stencil's step), not outside it."""
    calls: list[np.ndarray] = []
    H = np.array([[-50.0, 0.0], [0.0, -5.0]])
    x, _, _ = maximise.maximise(
        _quadratic(H, np.array([3.0, 0.5]), calls),
        np.array([-1.0, -1.0]),
        (maximise.INDEX_AXIS, maximise.SHARE_AXIS),
    )
    upper = maximise.INDEX_AXIS.upper - maximise.INDEX_AXIS.h
    assert x[0] == pytest.approx(upper) and x[1] == pytest.approx(0.5, abs=5e-3)
    assert all(c[0] <= maximise.INDEX_AXIS.upper for c in calls)


def test_velocity_intervals_take_student_t() -> None:
    """White noise: n - p degrees of freedom (the variance factor is estimated). Estimated
    power-law noise: Satterthwaite's, from the spread of the plug-in velocity variance over
    the noise parameters, so the interval is wider than 1.96 sigma."""
    rng = np.random.default_rng(12)
    days = np.concatenate([[0], np.sort(rng.choice(np.arange(1, 1500), 1400, replace=False))])
    t = _noon("2012-01-01", days)
    draw = NoiseSimulator.of(-1.0, 3e-3, 1.5e-3, 1500).draw
    s = _series(t, np.column_stack([0.004 * (t - 2012) + draw(rng, days) for _ in range(3)]))
    white = fit_trajectory(s, noise="white", periods_yr=(1.0,))
    assert [c.velocity_dof for c in white.components] == [len(s) - 4] * 3
    np.testing.assert_allclose(
        white.velocity_interval95_mm_per_yr,
        scipy.stats.t.ppf(0.975, len(s) - 4) * white.velocity_sigma_mm_per_yr,
    )
    free = fit_trajectory(s, noise="powerlaw+white", periods_yr=(1.0,))
    dof = np.array([c.velocity_dof for c in free.components])
    assert np.all((dof > 2) & (dof < 200)), dof
    ratio = free.velocity_interval95_mm_per_yr / free.velocity_sigma_mm_per_yr
    np.testing.assert_allclose(ratio, scipy.stats.t.ppf(0.975, dof))
    assert np.all(ratio > 1.96)
