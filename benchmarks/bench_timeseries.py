"""Time-series fits: the fast exact likelihood against the dense one, and many stations.

Run: ``.venv/bin/python benchmarks/bench_timeseries.py [--stations 100] [--noise white]
[--dask-workers 2]``.
One component of a 10-year daily series (3,652 days, 5 % missing, flicker + white noise
drawn from the model): the time of one likelihood evaluation by
:func:`geodesy.timeseries.noise.component_likelihood` (O(N^2) Durbin-Levinson plus FFTs
and one matrix product for the missing days) and by
:func:`~geodesy.timeseries.noise.dense_log_likelihood` (n x n Cholesky), same parameters,
same run, with their ratio; then whole fits (``powerlaw+white``, ``flicker+white``) with
the number of evaluations. Last,
``geodesy series velocity`` over N synthetic 10-year three-component stations written as
series CSV files, in one process and on a local Dask cluster: wall time and the peak
memory of the command (its own resource.getrusage).
"""

from __future__ import annotations

import argparse
import datetime as dt
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _timing import SELF_MEASURED, median_time

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from experiments.timeseries_mc import calendar_epochs
from geodesy.timeseries import TimeSeries, fit_trajectory, trajectory, write_series
from geodesy.timeseries.noise import (
    NoiseSimulator,
    component_likelihood,
    dense_log_likelihood,
    one_blas_thread,
)
from geodesy.timeseries.series import days_since_first


def synthetic(
    rng: np.random.Generator, sim: NoiseSimulator, n_days: int, station: str
) -> TimeSeries:
    kept = np.sort(rng.choice(np.arange(1, n_days + 1), int(0.95 * n_days), replace=False))
    days = np.concatenate([[0], kept])
    t = calendar_epochs(dt.date(2010, 1, 1), days)
    enu = np.column_stack([0.005 * (t - t[0]) + sim.draw(rng, days) for _ in range(3)])
    cov = np.broadcast_to(np.eye(3) * 2.25e-6, (len(t), 3, 3)).copy()
    return TimeSeries(station, t, enu, cov)


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--stations", type=int, default=100)
    p.add_argument("--noise", default="powerlaw+white", help="noise model of the many-station run")
    p.add_argument(
        "--dask-workers", type=int, default=2, help="also on a local Dask cluster (0: not)"
    )
    args = p.parse_args()
    rng = np.random.default_rng(3)
    n_days = 3652
    sim = NoiseSimulator.of(-1.0, 3e-3, 1.5e-3, n_days)
    s = synthetic(rng, sim, n_days, "BNCH")
    X = trajectory.design_matrix(s.epochs, float(s.epochs.mean()), (1.0, 0.5), (), ())
    days = days_since_first(s.epochs)
    y = s.enu_m[:, 0]
    z, Z, obs = y[1:] - y[0], X[1:, 1:] - X[0, 1:], days[1:]
    with one_blas_thread():  # as fit_trajectory runs them
        fast = median_time(lambda: component_likelihood(-1.0, 0.5, obs, Z, z), repeats=5)
    dense = median_time(lambda: dense_log_likelihood(-1.0, 0.5, obs, Z, z), repeats=3)
    a = component_likelihood(-1.0, 0.5, obs, Z, z).log_likelihood
    b = dense_log_likelihood(-1.0, 0.5, obs, Z, z).log_likelihood
    print(f"one component, {len(s)} records over {n_days} days ({n_days + 1 - len(s)} missing)")
    print(
        f"  likelihood evaluation: fast {fast * 1e3:.1f} ms, dense {dense * 1e3:.0f} ms, "
        f"ratio x{dense / fast:.1f} (log-likelihoods {a:.6f} / {b:.6f})"
    )
    one = TimeSeries("BNCH", s.epochs, np.column_stack([y, y, y]), s.cov_enu_m2)
    counter = {"n": 0}
    original = trajectory.likelihood

    def counted(*a, **k):
        counter["n"] += 1
        return original(*a, **k)

    trajectory.likelihood = counted
    for model in ("powerlaw+white", "flicker+white"):
        counter["n"] = 0
        t0 = time.perf_counter()
        fit = fit_trajectory(one, noise=model)
        per_component = (time.perf_counter() - t0) / 3
        evals = counter["n"] / 3
        print(
            f"  {model}: {per_component:.2f} s per component, {evals:.0f} evaluations "
            f"(dense: about {evals * dense:.0f} s), velocity {fit.velocity_mm_per_yr[0]:.3f} "
            f"+- {fit.velocity_sigma_mm_per_yr[0]:.3f} mm/yr, "
            f"index {fit.components[0].noise.kappa:.2f}"
        )
    trajectory.likelihood = original
    with tempfile.TemporaryDirectory() as tmp:
        files = []
        for k in range(args.stations):
            path = Path(tmp) / f"S{k:03d}.csv"
            write_series(synthetic(rng, sim, n_days, f"S{k:03d}"), path)
            files.append(str(path))
        runs = [("in this process", [])]
        cluster = None
        if args.dask_workers:
            from distributed import LocalCluster

            cluster = LocalCluster(
                n_workers=args.dask_workers,
                threads_per_worker=1,
                host="127.0.0.1",
                dashboard_address=None,
                silence_logs=40,
            )
            runs.append(
                (f"Dask, {args.dask_workers} workers", ["--scheduler", cluster.scheduler_address])
            )
        for label, extra in runs:
            out = Path(tmp) / "v.csv"
            command = ["series", "velocity", *files, "--noise", args.noise, "-o", str(out), *extra]
            t0 = time.perf_counter()
            done = subprocess.run(
                [sys.executable, "-c", SELF_MEASURED, *command],
                check=True,
                stderr=subprocess.PIPE,
                text=True,
            )
            wall = time.perf_counter() - t0
            peak = done.stderr.strip().splitlines()[-1]
            print(
                f"geodesy series velocity, {args.stations} stations x 10 years, --noise "
                f"{args.noise} and MIDAS, {label}: {wall:.1f} s "
                f"({wall / args.stations:.2f} s per station), peak RSS of the command {peak}"
            )
        if cluster is not None:
            cluster.close()


if __name__ == "__main__":
    main()
