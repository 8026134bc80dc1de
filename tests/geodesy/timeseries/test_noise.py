"""The fast likelihood of power-law + white noise against dense linear algebra."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from geodesy.timeseries import noise, trajectory
from geodesy.timeseries.noise import (
    DensePrecision,
    GappedPrecision,
    NoiseSimulator,
    component_likelihood,
    dense_log_likelihood,
    observed_precision,
)
from geodesy.timeseries.series import TimeSeries
from geodesy.timeseries.toeplitz import (
    DAY_YR,
    ToeplitzInverse,
    durbin_levinson,
    increment_autocovariance,
    increment_covariance_column,
)

KAPPAS = (-2.9, -2.0, -1.4, -1.0, -0.5, 0.0, 0.5)


def test_increments_of_the_named_processes() -> None:
    np.testing.assert_allclose(increment_autocovariance(-2.0, 4), [1, 0, 0, 0])  # random walk
    np.testing.assert_allclose(increment_autocovariance(0.0, 4), [2, -1, 0, 0], atol=1e-15)  # white
    g = increment_autocovariance(-1.0, 3)  # flicker: d' = -1/2
    assert g[0] == pytest.approx(4 / np.pi) and g[1] == pytest.approx(-4 / (3 * np.pi))


@pytest.mark.parametrize("kappa", KAPPAS)
def test_durbin_and_gohberg_semencul(kappa: float) -> None:
    c = increment_covariance_column(kappa, 0.7, 150)
    T = scipy.linalg.toeplitz(c)
    x, logdet = durbin_levinson(c)
    np.testing.assert_allclose(x, np.linalg.solve(T, np.eye(150)[:, 0]), rtol=1e-9, atol=1e-12)
    assert logdet == pytest.approx(np.linalg.slogdet(T)[1], rel=1e-12, abs=1e-10)
    V = np.random.default_rng(0).normal(size=(150, 4))
    np.testing.assert_allclose(
        ToeplitzInverse.of(c).solve_rows(V.T).T, np.linalg.solve(T, V), rtol=1e-8, atol=1e-8
    )


def _short_series(rng: np.random.Generator, n: int = 300, span: int = 340):
    days = np.sort(rng.choice(np.arange(1, span), n, replace=False))
    t = days * DAY_YR
    X = np.column_stack([t, np.sin(2 * np.pi * t), np.cos(2 * np.pi * t), t >= 0.5])
    y = 0.004 * t + rng.normal(scale=0.002, size=n)
    return days, X, y


@pytest.mark.parametrize(
    ("kappa", "fraction"), [(-1.0, 0.6), (-2.0, 0.1), (-0.3, 0.9), (0.4, 0.5), (-2.8, 0.02)]
)
def test_fast_likelihood_equals_dense(kappa: float, fraction: float) -> None:
    """300 daily points with 40 missing days: 1e-8 relative in the log-likelihood."""
    days, X, y = _short_series(np.random.default_rng(3))
    fast = component_likelihood(kappa, fraction, days, X, y)
    dense = dense_log_likelihood(kappa, fraction, days, X, y)
    assert fast.log_likelihood == pytest.approx(dense.log_likelihood, rel=1e-8)
    np.testing.assert_allclose(fast.parameters, dense.parameters, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(fast.normal_inverse, dense.normal_inverse, rtol=1e-7, atol=1e-14)


def test_no_gaps_and_all_gaps_paths() -> None:
    days = np.arange(1, 201)
    X = np.column_stack([days * DAY_YR])
    y = np.random.default_rng(4).normal(size=200) * 1e-3
    P = GappedPrecision.of(increment_covariance_column(-1.0, 0.5, 200), days - 1)
    assert P.missing.size == 0
    assert component_likelihood(-1.0, 0.5, days, X, y).log_likelihood == pytest.approx(
        dense_log_likelihood(-1.0, 0.5, days, X, y).log_likelihood, rel=1e-10
    )


@pytest.mark.parametrize("model", ["powerlaw+white", "flicker+white"])
def test_whole_fit_equals_the_dense_fit(monkeypatch, model: str) -> None:
    """The same maximisation on the dense likelihood: the velocity sigma to 1e-4."""
    rng = np.random.default_rng(5)
    days = np.concatenate([[0], np.sort(rng.choice(np.arange(1, 330), 299, replace=False))])
    t = 2020.0 + days * DAY_YR  # within one year: the calendar and the 365.25-day grid agree
    draw = NoiseSimulator.of(-1.0, 4e-3, 1e-3, 330).draw
    enu = np.column_stack([0.01 * (t - 2020) + draw(rng, days) for _ in range(3)])
    cov = np.broadcast_to(np.eye(3) * 4e-6, (300, 3, 3)).copy()
    s = TimeSeries("SYN1", t, enu, cov)
    fast = trajectory.fit_trajectory(s, noise=model, periods_yr=(1.0,))
    monkeypatch.setattr(trajectory, "likelihood", noise.dense_log_likelihood)
    dense = trajectory.fit_trajectory(s, noise=model, periods_yr=(1.0,))
    np.testing.assert_allclose(
        fast.velocity_sigma_mm_per_yr, dense.velocity_sigma_mm_per_yr, rtol=1e-4
    )
    np.testing.assert_allclose(fast.velocity_mm_per_yr, dense.velocity_mm_per_yr, rtol=1e-6)
    assert fast.log_likelihood == pytest.approx(dense.log_likelihood, rel=1e-8)


def test_gram_and_solve_of_the_gapped_precision_equal_the_dense_inverse() -> None:
    days, X, y = _short_series(np.random.default_rng(8))
    c = increment_covariance_column(-1.3, 0.4, int(days[-1]))
    P = GappedPrecision.of(c, days - 1)
    T = scipy.linalg.toeplitz(c)
    C = np.cumsum(np.cumsum(T, axis=0), axis=1)[np.ix_(days - 1, days - 1)]
    V = np.column_stack([X, y])
    np.testing.assert_allclose(P.gram(V), V.T @ np.linalg.solve(C, V), rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(P.solve(V), np.linalg.solve(C, V), rtol=1e-8, atol=1e-8)
    assert P.logdet == pytest.approx(np.linalg.slogdet(C)[1], rel=1e-10)


@pytest.mark.parametrize(
    ("kappa", "amplitude", "white"), [(-1.0, 3e-3, 1.5e-3), (-1.6, 2e-3, 1e-3)]
)
def test_structure_function_start_is_near_the_truth(
    kappa: float, amplitude: float, white: float
) -> None:
    """The moment start of the search: within 0.35 of the index and, at the true index,
    within a factor 1.5 of the share of the power law (a = amplitude^2 dT^(-kappa/2),
    b = white^2); index and share trade off along a ridge, so the share at the estimated
    index is not compared."""
    rng = np.random.default_rng(11)
    days = np.concatenate([[0], np.sort(rng.choice(np.arange(1, 2000), 1900, replace=False))])
    r = NoiseSimulator.of(kappa, amplitude, white, 2000).draw(rng, days)
    k0, _ = noise.structure_function_start(days, r)
    assert k0 == pytest.approx(kappa, abs=0.35)
    a = amplitude**2 * DAY_YR ** (-kappa / 2)
    k1, f1 = noise.structure_function_start(days, r, kappa=kappa)
    assert k1 == kappa and 1 / 1.5 < f1 / (a / (a + white**2)) < 1.5


@pytest.mark.parametrize("kappa", [-1.0, -0.4, -1.8])
def test_the_dense_precision_of_sparse_records_equals_the_gapped_one(kappa: float) -> None:
    """Weekly records over two years (few records, a long grid: the dense form) give what
    the gapped form gives, step quadratics included."""
    rng = np.random.default_rng(5)
    days = np.arange(7, 730, 7) + rng.integers(-2, 3, 104)
    fraction = 0.7
    dense = DensePrecision.of(kappa, fraction, days - 1)
    gapped = GappedPrecision.of(
        increment_covariance_column(kappa, fraction, int(days[-1])), days - 1
    )
    assert isinstance(observed_precision(kappa, fraction, days), DensePrecision)
    u = rng.standard_normal((len(days), 3))
    np.testing.assert_allclose(dense.gram(u), gapped.gram(u), rtol=1e-8)
    np.testing.assert_allclose(dense.solve(u), gapped.solve(u), rtol=1e-7, atol=1e-9)
    assert dense.logdet == pytest.approx(gapped.logdet, rel=1e-10)
    np.testing.assert_allclose(
        dense.step_quadratic()[days - 1], gapped.step_quadratic()[days - 1], rtol=1e-8
    )
    daily = np.setdiff1d(np.arange(1, 730), rng.choice(730, 30))
    assert isinstance(observed_precision(kappa, fraction, daily), GappedPrecision)
