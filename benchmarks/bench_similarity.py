"""Time and peak memory per estimate, per method, against the isotropic closed form.

Run: ``make bench`` (or ``.venv/bin/python benchmarks/bench_similarity.py [--sizes 10 1000]``).
Prints one table; the ratio column is the time of a method over the time of the
isotropic closed form measured in the same run on the same data.
"""

from __future__ import annotations

import argparse
import time
import tracemalloc

import numpy as np
from scipy.spatial.transform import Rotation

from geodesy import METHODS, estimate_similarity

SEED = 2026
SIGMA_M = 5e-3


def make_problem(n: int, rng: np.random.Generator):
    """A regional network (radius 50 km) moved by a small similarity, anisotropic noise."""
    centre = np.array([4.2e6, 2.3e6, 4.2e6])
    src = centre + rng.normal(scale=5e4, size=(n, 3))
    tgt = (1 + 2e-6) * Rotation.from_rotvec([1e-7, -2e-7, 3e-7]).apply(src) + [0.1, -0.2, 0.05]
    R = Rotation.random(n, random_state=rng).as_matrix()
    cov = R @ (np.array([1.0, 1.0, 25.0])[:, None] * SIGMA_M**2 * np.swapaxes(R, 1, 2))
    noise = np.einsum("nij,nj->ni", np.linalg.cholesky(cov), rng.standard_normal((n, 3)))
    return src, tgt + noise, cov, cov.copy()


def measure(args, method: str, repeats: int) -> tuple[float, float, int]:
    """(median seconds, peak MiB, iterations)."""
    estimate_similarity(*args, method=method)  # warm-up (imports, caches)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = estimate_similarity(*args, method=method)
        times.append(time.perf_counter() - t0)
    tracemalloc.start()
    estimate_similarity(*args, method=method)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return float(np.median(times)), peak / 2**20, res.iterations


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 1_000, 100_000])
    opts = parser.parse_args()
    rng = np.random.default_rng(SEED)
    print(f"{'N':>8} {'method':<24} {'time [ms]':>11} {'ratio':>8} {'iter':>5} {'peak [MiB]':>11}")
    for n in opts.sizes:
        args = make_problem(n, rng)
        repeats = max(3, min(200, 200_000 // (n * 20)))
        base = None
        # "isotropic" first: the baseline of the ratio column
        for method in ("isotropic", *(m for m in METHODS if m != "isotropic")):
            sec, peak, it = measure(args, method, repeats)
            base = sec if base is None else base
            print(
                f"{n:>8} {method:<24} {1e3 * sec:>11.3f} {sec / base:>8.2f} {it:>5} {peak:>11.3f}"
            )


if __name__ == "__main__":
    main()
