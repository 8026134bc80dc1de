"""Time and peak memory of two-view triangulation, vectorised against a per-point loop.

Run: ``make bench`` (or ``.venv/bin/python benchmarks/bench_triangulation.py [--sizes 121 10000]``).
Points on a tilted plane 10 units in front of two cameras 2 units apart (f = 600 px),
sigma = 1 px. For each size and operation: the median time of one vectorised call,
its time per point, and the ratio of the per-point loop (the same call on one point
at a time, timed on the first 200 points, in the same run) to the vectorised call.
"""

from __future__ import annotations

import argparse
import tracemalloc
from collections.abc import Callable
from functools import partial

import numpy as np
from _timing import median_time

from geodesy.photogrammetry import homography_from_plane, triangulate, triangulate_planar
from geodesy.photogrammetry.cameras import look_at

SEED = 7
SIGMA_PX = 1.0
LOOP_POINTS = 200


def make_problem(n: int, rng: np.random.Generator):
    tilt = np.radians(30.0)
    normal = np.array([0.0, -np.sin(tilt), -np.cos(tilt)])
    u = np.array([1.0, 0.0, 0.0])
    v = np.cross(normal, u)
    a, b = rng.uniform(-2.0, 2.0, size=(2, n))
    X = a[:, None] * u + b[:, None] * v
    cam1 = look_at([-1.0, 0.0, -10.0], [0.0, 0.0, 0.0], 600.0)
    cam2 = look_at([1.0, 0.0, -10.0], [0.0, 0.0, 0.0], 600.0)
    p1 = cam1.project(X) + rng.normal(scale=SIGMA_PX, size=(n, 2))
    p2 = cam2.project(X) + rng.normal(scale=SIGMA_PX, size=(n, 2))
    return p1, p2, cam1, cam2, homography_from_plane(normal, 0.0, cam1, cam2)


def peak_mib(fn: Callable[[], object]) -> float:
    tracemalloc.start()
    fn()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak / 2**20


def bench_size(n: int, rng: np.random.Generator) -> None:
    """Print one row per operation for ``n`` points."""
    p1, p2, cam1, cam2, H = make_problem(n, rng)
    ops = {
        "general": partial(triangulate, cam1=cam1, cam2=cam2),
        "general + covariance": partial(triangulate, cam1=cam1, cam2=cam2, sigma_px=SIGMA_PX),
        "planar exact": partial(triangulate_planar, cam1=cam1, cam2=cam2, H=H),
        "planar exact + covariance": partial(
            triangulate_planar, cam1=cam1, cam2=cam2, H=H, sigma_px=SIGMA_PX
        ),
    }
    repeats = 5 if n <= 10_000 else 3
    m = min(n, LOOP_POINTS)
    for name, op in ops.items():
        t = median_time(partial(op, p1, p2), repeats)
        loop = median_time(partial(per_point_loop, op, p1[:m], p2[:m]), 3)
        peak = peak_mib(partial(op, p1, p2))
        per_point = t / n
        print(
            f"{n:>8} {name:<30} {1e3 * t:>10.2f} {1e6 * per_point:>15.2f} "
            f"{loop / m / per_point:>16.1f} {peak:>11.1f}"
        )


def per_point_loop(op: Callable[..., object], p1: np.ndarray, p2: np.ndarray) -> None:
    for i in range(len(p1)):
        op(p1[i : i + 1], p2[i : i + 1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sizes", type=int, nargs="+", default=[121, 10_000, 100_000])
    opts = parser.parse_args()
    rng = np.random.default_rng(SEED)
    print(
        f"{'N':>8} {'operation':<30} {'time [ms]':>10} {'per point [us]':>15} "
        f"{'loop/vectorised':>16} {'peak [MiB]':>11}"
    )
    for n in opts.sizes:
        bench_size(n, rng)


if __name__ == "__main__":
    main()
