"""The combinatorial stable-point search: pruned by triples against fitting every subset.

Run: ``.venv/bin/python benchmarks/bench_combinatorial.py``. On the real 13-station
SINEX pair of ``data/sinex/`` (constraints kept and removed, full and block
covariances) and on a seeded synthetic network, times ``analyze_deformation(...,
detection="combinatorial")`` (the pruned, exact search) and, in the same run, the
baseline that fits every subset from the largest size down to the first size where
one passes (what the search did before pruning; same subset chosen, checked). Prints
seconds, fits and the ratio.
"""

from __future__ import annotations

import sys
import time
from itertools import combinations
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from experiments.sinex_pair import pair
from geodesy import AnalysisOptions, analyze_deformation
from geodesy.deformation.statistics import critical_two_j
from geodesy.similarity import estimate_similarity
from tests.networks import make_network, perturb


def subset_covariance(cov: np.ndarray, idx: list[int]) -> np.ndarray:
    """The stations ``idx`` of (n, 3, 3) blocks or of a (3n, 3n) matrix."""
    if cov.ndim == 3:
        return cov[idx]
    rows = (3 * np.asarray(idx)[:, None] + np.arange(3)).ravel()
    return cov[np.ix_(rows, rows)]


def exhaustive(src, tgt, scov, tcov, covariance: str) -> tuple[tuple[int, ...], int]:
    """Every subset from the largest size down; the passing one with the smallest J."""
    n, fits = len(src), 0
    for size in range(n, 2, -1):
        best = None
        limit = critical_two_j(3 * size - 7)
        for subset in combinations(range(n), size):
            idx = list(subset)
            fit = estimate_similarity(
                src[idx],
                tgt[idx],
                subset_covariance(scov, idx),
                subset_covariance(tcov, idx),
                covariance=covariance,
            )
            fits += 1
            if 2 * fit.cost <= limit and (best is None or fit.cost < best[0]):
                best = (fit.cost, subset)
        if best is not None:
            return best[1], fits
    return tuple(range(n)), fits


def run(name: str, src, tgt, scov, tcov, covariance: str) -> None:
    t0 = time.perf_counter()
    res = analyze_deformation(
        src,
        tgt,
        scov,
        tcov,
        options=AnalysisOptions(covariance=covariance, detection="combinatorial"),
    )
    pruned = time.perf_counter() - t0
    fits = (
        int(res.history[-1].rsplit("(", 1)[1].split()[0]) if "fits in all" in res.history[-1] else 1
    )
    t0 = time.perf_counter()
    subset, all_fits = exhaustive(src, tgt, scov, tcov, covariance)
    full = time.perf_counter() - t0
    stable = tuple(i for i, s in enumerate(res.stations) if s.stable)
    same = "same subset" if stable == subset else f"DIFFERENT: {stable} vs {subset}"
    print(
        f"{name:<34} pruned {pruned:7.2f} s ({fits:5d} fits)   every subset {full:7.2f} s "
        f"({all_fits:5d} fits)   x{full / pruned:6.1f}   {same}"
    )


def main() -> None:
    for constraints in ("keep", "remove"):
        p = pair(constraints)
        s, t = p.covariances
        for covariance in ("full", "blocks"):
            run(
                f"SINEX pair, {constraints}, {covariance}",
                p.source.xyz,
                p.target.xyz,
                s,
                t,
                covariance,
            )
    rng = np.random.default_rng(7)
    net = make_network(rng, n=12)
    src = perturb(rng, net.source_true, net.source_cov)
    tgt = perturb(rng, net.target_true, net.target_cov)
    tgt[:3] += np.array([0.03, -0.02, 0.04])
    run("synthetic 12 stations, 3 moved", src, tgt, net.source_cov, net.target_cov, "blocks")


if __name__ == "__main__":
    main()
