"""Time and peak memory per estimate, per method, against the isotropic closed form.

Run: ``make bench`` (or ``.venv/bin/python benchmarks/bench_similarity.py [--sizes 10 1000]``).
Prints one table; the ratio column is the time of a method over the time of the
isotropic closed form measured in the same run on the same data. Then the two
references of issue 14: a plain numpy closed-form pass (centroids, SVD) at N = 100,000
and ``scipy.optimize.least_squares`` minimising the same J at N = 2,000, first with the
default allocator and then with :func:`geodesy.allocator.keep_freed_memory` (as the CLI
and the service run).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
import tracemalloc
from functools import partial

import numpy as np
from scipy.spatial.transform import Rotation

from geodesy import METHODS, estimate_similarity
from geodesy.allocator import keep_freed_memory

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


def plain_closed_form(src: np.ndarray, tgt: np.ndarray) -> np.ndarray:
    """The least a closed-form answer costs: centroids, the 3x3 cross-covariance, one SVD
    (no validation, no covariance), as the reference of the ML estimate's cost."""
    cs, ct = src.mean(axis=0), tgt.mean(axis=0)
    x, y = src - cs, tgt - ct
    U, _, Vt = np.linalg.svd(y.T @ x)
    R = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
    s = np.sqrt(np.sum(y * y) / np.sum(x * x))
    return np.concatenate([ct - s * R @ cs, [s]])


def least_squares_fit(src, tgt, cs, ct) -> float:
    """Seconds of ``scipy.optimize.least_squares`` minimising the same J from the identity:
    the whitened residual ``L_a^-1 e_a`` with ``L_a`` the Cholesky factor of
    ``S V_a S^T + V'_a``, in the conditioned coordinates, (dq, tau) as unknowns."""
    from scipy.optimize import least_squares

    from geodesy.rotation import scale_rotation_minus_identity

    c = src.mean(axis=0)
    L = np.sqrt(np.mean(np.sum((src - c) ** 2, axis=1)))
    x, d, vs, vt = (src - c) / L, (tgt - src) / L, cs / L**2, ct / L**2

    def whitened(theta: np.ndarray) -> np.ndarray:
        s_minus_i = scale_rotation_minus_identity(theta[:4])
        S = s_minus_i + np.eye(3)
        e = d - x @ s_minus_i.T - theta[4:]
        chol = np.linalg.cholesky(S @ vs @ S.T + vt)
        return np.linalg.solve(chol, e[..., None])[..., 0].ravel()

    t0 = time.perf_counter()
    least_squares(whitened, np.zeros(7), method="lm", xtol=1e-12, ftol=1e-12)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 1_000, 100_000])
    parser.add_argument("--references", choices=["default", "keep_freed_memory"])
    opts = parser.parse_args()
    if opts.references:
        references(opts.references)
        return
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
    # the two references of issue 14, each in a fresh process (the allocator adapts to what
    # a process has freed before): with the default allocator, and as the CLI and the
    # service run (geodesy.allocator)
    for allocator in ("default", "keep_freed_memory"):
        out = subprocess.run(
            [sys.executable, __file__, "--references", allocator],
            capture_output=True,
            text=True,
            check=True,
        )
        print(out.stdout, end="")


def references(allocator: str) -> None:
    """Print the ratios of issue 14 for one allocator setting (in its own process)."""
    if allocator == "keep_freed_memory" and not keep_freed_memory():
        print("keep_freed_memory(): not available on this platform")
        return
    rng = np.random.default_rng(SEED + 1)
    small = make_problem(2_000, rng)
    estimate_similarity(*make_problem(10, rng))  # imports
    for n in (100_000, 10_000, 1_000):
        data = make_problem(n, rng)
        repeats = max(5, 200_000 // n)
        plain = min(_seconds(partial(plain_closed_form, *data[:2])) for _ in range(repeats))
        ml = min(_seconds(partial(estimate_similarity, *data)) for _ in range(repeats))
        tracemalloc.start()
        estimate_similarity(*data)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        print(
            f"{allocator} allocator: N = {n:,}: plain numpy closed form {1e3 * plain:.2f} ms, "
            f"modified Gauss-Helmert {1e3 * ml:.1f} ms: x{ml / plain:.1f}; "
            f"peak {peak / n:.0f} bytes per station"
        )
    lsq = least_squares_fit(*small)
    ml = min(_seconds(lambda: estimate_similarity(*small)) for _ in range(5))
    print(
        f"{allocator} allocator: N = 2,000: scipy least_squares from the identity "
        f"{1e3 * lsq:.0f} ms, modified Gauss-Helmert {1e3 * ml:.1f} ms: x{lsq / ml:.1f}"
    )


def _seconds(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


if __name__ == "__main__":
    main()
