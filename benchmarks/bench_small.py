"""Small problems, where monitoring lives (issue 24): the project's per-call cost against
the plain numpy closed form (Umeyama: centroids, 3x3 cross-covariance, SVD, scale) in the
same run, on the same data.

Run: ``.venv/bin/python benchmarks/bench_small.py``. Prints one line per case: the
project's time, the baseline's, and their ratio (the issue's targets: the N = 10
modified Gauss-Helmert estimate within 10x one Umeyama call, ``method="isotropic"``
within 3x the closed form at every N, the MGH batch of 1,000 x 20 within 5x a
vectorised Umeyama).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from functools import partial

import numpy as np
from bench_similarity import make_problem

from geodesy import EstimationOptions, estimate_similarity, estimate_similarity_batch


def per_call(fn: Callable[[], object], budget_s: float = 0.5) -> float:
    """Least time of one call (s) over 7 batches that together take about ``budget_s`` (the
    least: interference from elsewhere on the machine only adds)."""
    fn()
    t0 = time.perf_counter()
    fn()
    one = max(time.perf_counter() - t0, 1e-7)
    calls = max(1, int(budget_s / 7 / one))
    times = []
    for _ in range(7):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        times.append((time.perf_counter() - t0) / calls)
    return min(times)


def umeyama(src: np.ndarray, tgt: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Scale, rotation and translation of ``tgt ~ s R src + t``: the closed form."""
    mu_s, mu_t = src.mean(axis=0), tgt.mean(axis=0)
    xs, xt = src - mu_s, tgt - mu_t
    U, S, Vt = np.linalg.svd(xt.T @ xs)
    d = np.sign(np.linalg.det(U) * np.linalg.det(Vt))
    D = np.array([1.0, 1.0, d])
    R = (U * D) @ Vt
    s = float((S * D).sum() / (xs * xs).sum())
    return s, R, mu_t - s * R @ mu_s


def umeyama_batch(src: np.ndarray, tgt: np.ndarray) -> tuple[np.ndarray, ...]:
    """:func:`umeyama` of ``(B, n, 3)`` stacks at once."""
    mu_s, mu_t = src.mean(axis=1, keepdims=True), tgt.mean(axis=1, keepdims=True)
    xs, xt = src - mu_s, tgt - mu_t
    U, S, Vt = np.linalg.svd(np.einsum("bni,bnj->bij", xt, xs))
    d = np.sign(np.linalg.det(U) * np.linalg.det(Vt))
    D = np.stack([np.ones_like(d), np.ones_like(d), d], axis=1)
    R = (U * D[:, None, :]) @ Vt
    s = (S * D).sum(axis=1) / (xs * xs).sum(axis=(1, 2))
    t = mu_t[:, 0] - s[:, None] * np.einsum("bij,bj->bi", R, mu_s[:, 0])
    return s, R, t


def main() -> None:
    rng = np.random.default_rng(2026)
    rows = []
    src, tgt, cs, ct = make_problem(10, rng)
    ours = per_call(lambda: estimate_similarity(src, tgt, cs, ct))
    base = per_call(lambda: umeyama(src, tgt))
    rows.append(("one estimate, N = 10, modified Gauss-Helmert", ours, base, "Umeyama"))
    for n in (10, 1_000, 100_000):
        src, tgt, cs, ct = make_problem(n, rng)
        ours = per_call(partial(estimate_similarity, src, tgt, cs, ct, method="isotropic"))
        base = per_call(partial(umeyama, src, tgt))
        rows.append((f'method="isotropic", N = {n:,}', ours, base, "Umeyama"))
    problems = [make_problem(20, rng) for _ in range(1_000)]
    S, T, CS, CT = (np.stack([p[k] for p in problems]) for k in range(4))
    opts = EstimationOptions()
    ours = per_call(lambda: estimate_similarity_batch(S, T, CS, CT, options=opts), 2.0)
    base = per_call(lambda: umeyama_batch(S, T), 2.0)
    rows.append(("estimate_similarity_batch, 1,000 x 20, MGH", ours, base, "vectorised Umeyama"))
    print(f"{'case':48s} {'project':>12s} {'baseline':>12s} {'ratio':>7s}  baseline")
    for case, ours, base, what in rows:
        print(f"{case:48s} {ours * 1e3:9.3f} ms {base * 1e3:9.3f} ms {ours / base:6.1f}x  {what}")


if __name__ == "__main__":
    main()
