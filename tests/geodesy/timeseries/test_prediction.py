"""Predictions under power-law noise: equal to dense kriging, and honest in a Monte Carlo."""

from __future__ import annotations

import numpy as np

from geodesy.timeseries import TimeSeries, fit_trajectory
from geodesy.timeseries.noise import NoiseSimulator
from geodesy.timeseries.prediction import conditional_powerlaw, summed_increment_variance
from geodesy.timeseries.toeplitz import DAY_YR, increment_autocovariance


def test_summed_increment_variance() -> None:
    gamma = increment_autocovariance(-1.3, 12)
    V = summed_increment_variance(-1.3, 11)
    for m in (1, 2, 7, 11):
        i = np.arange(m)
        assert np.isclose(V[m], gamma[np.abs(i[:, None] - i[None, :])].sum(), rtol=1e-13)


def test_the_fast_prediction_equals_dense_kriging() -> None:
    """300 records with gaps, targets before, inside and after them: the universal-kriging
    mean and error variance with the dense n x n covariance, to 1e-10."""
    rng = np.random.default_rng(2)
    days = np.concatenate([[0], np.sort(rng.choice(np.arange(1, 340), 299, replace=False))])
    kappa, a, b = -1.2, 3e-7, 2e-6
    V = summed_increment_variance(kappa, 2000)

    def K(s: np.ndarray, t: np.ndarray) -> np.ndarray:
        lag = np.abs(s[:, None] - t[None, :])
        return 0.5 * (V[np.abs(s)][:, None] + V[np.abs(t)][None, :] - V[lag])

    def design(d: np.ndarray) -> np.ndarray:
        t = d * DAY_YR
        return np.column_stack([np.ones_like(t), t, np.sin(2 * np.pi * t), np.cos(2 * np.pi * t)])

    S = a * K(days, days) + b * np.eye(len(days))
    X = design(days)
    y = X @ [0.01, 0.005, 0.002, 0.0] + np.linalg.cholesky(S) @ rng.standard_normal(len(days))
    Si = np.linalg.inv(S)
    cov_beta = np.linalg.inv(X.T @ Si @ X)
    r = y - X @ (cov_beta @ X.T @ Si @ y)
    targets = np.array([-30, 5, 100, 339, 400, 700])
    c = a * K(days, targets)
    G = design(targets) - c.T @ Si @ X
    var = (
        a * V[np.abs(targets)]
        - np.einsum("nq,nq->q", c, Si @ c)
        + np.einsum("qi,ij,qj->q", G, cov_beta, G)
    )
    mean, variance = conditional_powerlaw(
        kappa, a, b, days, r, X, cov_beta, targets, design(targets)
    )
    np.testing.assert_allclose(mean, c.T @ Si @ r, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(variance, var, rtol=1e-10)


def test_prediction_errors_match_their_covariance() -> None:
    """Seeded Monte Carlo: two years of daily records (flicker 3 mm/yr^0.25 + 1.5 mm white,
    a trend), fitted with flicker+white and predicted at a missing day inside, at the
    last record and 90 and 365 days after it. The errors of the predicted position
    (trajectory plus power law, no white noise) over their predicted sigma have a mean
    square near 1 at each target (72 samples: 3 sigma of the mean square is 0.5)."""
    rng = np.random.default_rng(30)
    n_days, horizon = 730, 365
    power_law = NoiseSimulator.of(-1.0, 3e-3, 0.0, n_days + horizon)
    targets = np.array([300, n_days, n_days + 90, n_days + horizon])
    z2 = []
    for _ in range(24):
        days = np.setdiff1d(np.arange(n_days + 1), rng.choice(np.arange(1, n_days), 40))
        days = days[days != 300]
        every = np.arange(n_days + horizon + 1)
        p = np.column_stack([power_law.draw(rng, every) for _ in range(3)])
        t_all = 2015.0 + every * DAY_YR
        truth = 0.004 * (t_all - 2015.0)[:, None] + p
        enu = truth[days] + 1.5e-3 * rng.standard_normal((len(days), 3))
        cov = np.broadcast_to(np.eye(3) * 2.25e-6, (len(days), 3, 3)).copy()
        fit = fit_trajectory(
            TimeSeries("MC", t_all[days], enu, cov), noise="flicker+white", periods_yr=()
        )
        pos, pcov = fit.predict(t_all[targets])
        z2.append((pos - truth[targets]) ** 2 / np.diagonal(pcov, axis1=1, axis2=2))
    per_target = np.stack(z2).mean(axis=(0, 2))  # (trials, targets, E/N/U) -> targets
    assert np.all((per_target > 0.5) & (per_target < 1.6)), per_target
