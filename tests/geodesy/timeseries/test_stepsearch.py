"""The search for undocumented steps: its statistic against dense algebra, a step found
in flicker noise, and none in noise alone."""

from __future__ import annotations

import datetime as dt
import json
import re
from pathlib import Path

import numpy as np
import pytest

from geodesy import OptionError
from geodesy.cli import main
from geodesy.epochs import decimal_year
from geodesy.timeseries import TimeSeries, fit_trajectory
from geodesy.timeseries.noise import NoiseSimulator
from geodesy.timeseries.prediction import summed_increment_variance
from geodesy.timeseries.series import days_since_first
from geodesy.timeseries.stepsearch import _scan, find_steps


def _series(rng: np.random.Generator, n_days: int, step_day: int | None) -> TimeSeries:
    days = np.setdiff1d(np.arange(n_days + 1), rng.choice(np.arange(1, n_days), n_days // 20))
    first = dt.datetime(2012, 1, 1, 12)
    t = np.array([decimal_year(first + dt.timedelta(days=int(d))) for d in days])
    draw = NoiseSimulator.of(-1.0, 3e-3, 1.5e-3, n_days).draw
    enu = np.column_stack([0.004 * (t - 2012) + draw(rng, days) for _ in range(3)])
    if step_day is not None:
        enu += (days >= step_day)[:, None] * np.array([0.008, -0.006, 0.004])
    cov = np.broadcast_to(np.eye(3) * 2.25e-6, (len(t), 3, 3)).copy()
    return TimeSeries("STEP", t, enu, cov)


@pytest.mark.parametrize("noise", ["flicker+white", "white"])
def test_the_statistic_equals_dense_gls(noise: str) -> None:
    """For every record, the drop in the generalised residual sum of squares when a step
    before it joins the design, computed densely, to 1e-8."""
    rng = np.random.default_rng(4)
    s = _series(rng, 300, 150)
    fit = fit_trajectory(s, noise=noise, periods_yr=(1.0,))
    days = days_since_first(s.epochs)
    c = fit.components[0]
    X = fit.design(s.epochs)
    if noise == "white":
        var = s.sigma_enu_m[:, 0] ** 2
        S = np.diag(var * np.sum(c.residuals_m**2 / var) / (len(s) - X.shape[1]))
    else:
        a, b = c.noise.variances_m2
        V = summed_increment_variance(c.noise.kappa, 400)
        lag = np.abs(days[:, None] - days[None, :])
        S = 0.5 * a * (V[days][:, None] + V[days][None, :] - V[lag]) + b * np.eye(len(days))
    Si = np.linalg.inv(S)

    def rss(A: np.ndarray) -> float:
        beta = np.linalg.solve(A.T @ Si @ A, A.T @ Si @ s.enu_m[:, 0])
        r = s.enu_m[:, 0] - A @ beta
        return float(r @ Si @ r)

    base = rss(X)
    fast = _scan(c, fit, s, days, 0)
    for i in (1, 20, 149, 150, 151, 280, len(s) - 1):
        h = (np.arange(len(s)) >= i).astype(float)
        assert fast[i] == pytest.approx(base - rss(np.column_stack([X, h])), rel=1e-8), i


def test_a_step_in_flicker_noise_is_found_and_sized() -> None:
    rng = np.random.default_rng(7)
    s = _series(rng, 1500, 700)
    search = find_steps(s, noise="flicker+white", periods_yr=())
    assert len(search.steps) == 1
    step = search.steps[0]
    day = days_since_first(np.array([s.epochs[0], step.epoch]))[1]  # 00:00: rounds to the day
    assert abs(day - 700) <= 3
    truth = np.array([8.0, -6.0, 4.0])
    assert np.all(np.abs(step.size_mm - truth) < 3 * step.sigma_mm + 0.5), step
    assert step.statistic > search.penalty


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_no_step_is_found_in_noise_alone(seed: int) -> None:
    """Flicker + white noise without a step: nothing is kept under the noise model,
    while a white-noise search of the same series takes its wander for steps."""
    s = _series(np.random.default_rng(seed), 1500, None)
    assert find_steps(s, noise="flicker+white", periods_yr=()).steps == ()
    if seed == 1:
        assert len(find_steps(s, noise="white", periods_yr=()).steps) >= 1


def test_options() -> None:
    s = _series(np.random.default_rng(0), 200, None)
    with pytest.raises(OptionError, match="max_steps"):
        find_steps(s, max_steps=0)


def test_the_cli_reports_the_steps_it_found(capsys) -> None:
    mxtm = str(Path(__file__).resolve().parents[3] / "data" / "timeseries" / "MXTM.NA.tenv3")
    assert main(["series", "fit", mxtm, "--noise", "flicker+white", "--find-steps"]) == 0
    text = capsys.readouterr().out
    found = re.search(r"steps found \(statistic > BIC penalty 25\.2\): (\d{4}\.\d{4}) \(", text)
    assert found and 0 < float(found[1]) - 2017.7151 < 3.5 / 365  # the Puebla earthquake
    assert f"step {found[1]} [mm]" in text
    assert main(["series", "fit", mxtm, "--noise", "white", "--find-steps", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["step_penalty"] == pytest.approx(4 * np.log(548))
    assert all(st["statistic"] > doc["step_penalty"] for st in doc["steps_found"])


def test_the_reference_epoch_reaches_the_search(capsys) -> None:
    """--reference-epoch with --find-steps: the position parameter is at that epoch."""
    mxtm = str(Path(__file__).resolve().parents[3] / "data" / "timeseries" / "MXTM.NA.tenv3")
    args = ["series", "fit", mxtm, "--noise", "white", "--find-steps", "--json"]
    assert main([*args, "--reference-epoch", "2018.0"]) == 0
    assert json.loads(capsys.readouterr().out)["reference_epoch"] == 2018.0
    assert main(args) == 0
    assert json.loads(capsys.readouterr().out)["reference_epoch"] != 2018.0
