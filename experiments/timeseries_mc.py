"""Monte Carlo: does the velocity interval of each noise model cover the truth?

Run: ``.venv/bin/python experiments/timeseries_mc.py [--trials 100] [--years 10]``.
Seeded 10-year daily series, three independent components each (a trial is a
component; the trials are rounded up to a multiple of 3): a velocity of 5 mm/yr, an annual term
of 3 mm, flicker noise (index -1) with an amplitude drawn in 2-4 mm/yr^0.25, white
noise drawn in 1-2 mm, 5 % of the days missing (the model of
:mod:`geodesy.timeseries.noise`, drawn by :class:`~geodesy.timeseries.noise.NoiseSimulator`).
Each series is fitted with ``"powerlaw+white"``, ``"flicker+white"``, ``"white"`` and
MIDAS; printed per method: the fraction of trials whose 95 % interval
(``Trajectory.velocity_interval95_mm_per_yr``: Student's t with the velocity's degrees of
freedom; 1.96 sigma for MIDAS) covers the true velocity, the same for 1.96 sigma, the
median sigma, the RMS error, and for
``"powerlaw+white"`` the mean estimated index and its scatter.
"""

from __future__ import annotations

import argparse
import datetime as dt
import time

import numpy as np

from geodesy.epochs import decimal_year
from geodesy.timeseries import TimeSeries, fit_trajectory, midas_velocity
from geodesy.timeseries.noise import NoiseSimulator

TRUE_VELOCITY_MM_PER_YR = 5.0
METHODS = ("powerlaw+white", "flicker+white", "white", "midas")


def calendar_epochs(first: dt.date, days: np.ndarray) -> np.ndarray:
    """Decimal years of 12:00 on the calendar days ``days`` after ``first``."""
    return np.array(
        [
            decimal_year(dt.datetime.combine(first + dt.timedelta(days=int(d)), dt.time(12)))
            for d in days
        ]
    )


def run(trials: int, years: int, seed: int = 20) -> dict[str, dict[str, float]]:
    rng = np.random.default_rng(seed)
    n_days = round(years * 365.25)
    results: dict[str, list[tuple[float, float, float]]] = {m: [] for m in METHODS}
    kappas = []
    unit = NoiseSimulator.of(-1.0, 1.0, 0.0, n_days)  # flicker of unit amplitude, scaled below
    for _ in range(-(-trials // 3)):
        # three independent components of one series: three trials per fit
        kept = np.sort(rng.choice(np.arange(1, n_days + 1), int(0.95 * n_days), replace=False))
        days = np.concatenate([[0], kept])
        t = calendar_epochs(dt.date(2010, 1, 1), days)
        amplitude, white = rng.uniform(2e-3, 4e-3, 3), rng.uniform(1e-3, 2e-3, 3)
        noise = np.column_stack(
            [
                a * unit.draw(rng, days) + w * rng.standard_normal(len(days))
                for a, w in zip(amplitude, white, strict=True)
            ]
        )
        trend = TRUE_VELOCITY_MM_PER_YR * 1e-3 * (t - t[0]) + 3e-3 * np.sin(2 * np.pi * t)
        cov = np.broadcast_to(np.diag(white**2), (len(t), 3, 3)).copy()
        s = TimeSeries("MC", t, trend[:, None] + noise, cov)
        for model in METHODS[:3]:
            f = fit_trajectory(s, noise=model, periods_yr=(1.0,))
            results[model].extend(
                zip(
                    f.velocity_mm_per_yr,
                    f.velocity_sigma_mm_per_yr,
                    f.velocity_interval95_mm_per_yr,
                    strict=True,
                )
            )
            if model == "powerlaw+white":
                kappas.extend(c.noise.kappa for c in f.components)
        m = midas_velocity(s)
        sd = m.velocity_sigma_mm_per_yr
        results["midas"].extend(zip(m.velocity_mm_per_yr, sd, 1.96 * sd, strict=True))
    out = {}
    for model, rows in results.items():
        v, sd, half = np.array(rows).T
        err = v - TRUE_VELOCITY_MM_PER_YR
        out[model] = {
            "coverage": float(np.mean(np.abs(err) <= half)),
            "coverage_196": float(np.mean(np.abs(err) <= 1.96 * sd)),
            "median_sigma": float(np.median(sd)),
            "rms_error": float(np.sqrt(np.mean(err**2))),
        }
    out["powerlaw+white"]["kappa_mean"] = float(np.mean(kappas))
    out["powerlaw+white"]["kappa_sd"] = float(np.std(kappas, ddof=1)) if len(kappas) > 1 else 0.0
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--trials", type=int, default=100)
    p.add_argument("--years", type=int, default=10)
    args = p.parse_args()
    t0 = time.perf_counter()
    out = run(args.trials, args.years)
    elapsed = time.perf_counter() - t0
    n = 3 * -(-args.trials // 3)
    print(f"{n} trials (components) of {args.years}-year daily series ({elapsed:.0f} s)\n")
    print(
        "| method | 95 % interval covers the truth | +-1.96 sigma covers it | median sigma "
        "(mm/yr) | RMS error (mm/yr) |"
    )
    print("|---|---|---|---|---|")
    for model in METHODS:
        r = out[model]
        print(
            f"| {model} | {r['coverage']:.3f} | {r['coverage_196']:.3f} | "
            f"{r['median_sigma']:.3f} | {r['rms_error']:.3f} |"
        )
    r = out["powerlaw+white"]
    print(
        f"\nestimated spectral index: mean {r['kappa_mean']:.3f}, sd {r['kappa_sd']:.3f} (truth -1)"
    )


if __name__ == "__main__":
    main()
