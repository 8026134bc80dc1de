"""Batch benchmark: ``estimate_similarity_batch`` against a loop of ``estimate_similarity``.

Run: ``.venv/bin/python benchmarks/bench_batch.py``. Regional networks (ECEF), each
problem with its own small similarity and anisotropic noise; modified Gauss-Helmert,
default options. Prints, for B = 1,000 problems of 20 stations, the loop's time, the
batch's time (median of 5) and their ratio (the results agree to 1e-12, tests/geodesy/similarity/
test_batch.py), then the batch's time and peak memory (tracemalloc) for B = 100,000
problems of 10 stations.

Then the deformation analysis of a monitoring backfill: 1,000 daily epochs of the
synthetic slope network (``geodesy.samples.synthetic_monitoring_epochs``, 50 stations,
two of them moving from day 100 and 200) against its first day, detection "exclusion",
alpha 0.001. A loop of ``analyze_deformation`` against ``analyze_deformation_batch``
(the arrays), and against the batch with every epoch's ``DeformationResult`` built
(``DeformationBatch.result``, what ``geodesy.reprocess.analyze_epochs`` returns); the
decisions agree (tests/geodesy/deformation/test_batch.py, checked again here).
"""

from __future__ import annotations

import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

from geodesy import (
    AnalysisOptions,
    analyze_deformation,
    analyze_deformation_batch,
    estimate_similarity,
    estimate_similarity_batch,
)
from geodesy.pairing import pair_epochs, stack_pairs
from geodesy.samples import synthetic_monitoring_epochs

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tests.networks import regional_batch


def main() -> None:
    rng = np.random.default_rng(2026)
    args = regional_batch(rng, 1000, 20)
    estimate_similarity_batch(*(a[:10] for a in args))  # warm-up
    t0 = time.perf_counter()
    for b in range(1000):
        estimate_similarity(*(a[b] for a in args))
    loop = time.perf_counter() - t0
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        batch = estimate_similarity_batch(*args)
        times.append(time.perf_counter() - t0)
    fast = float(np.median(times))
    assert batch.ok.all()
    print(
        f"B = 1,000 x 20 stations: loop {loop:.3f} s, batch {fast:.3f} s, "
        f"x{loop / fast:.0f} ({1e6 * fast / 1000:.0f} us per problem)"
    )
    args = regional_batch(rng, 100_000, 10)
    tracemalloc.start()
    t0 = time.perf_counter()
    batch = estimate_similarity_batch(*args)
    fast = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert batch.ok.all()
    print(
        f"B = 100,000 x 10 stations: batch {fast:.2f} s ({1e6 * fast / 1e5:.0f} us per "
        f"problem), peak {peak / 2**20:.0f} MiB, iterations {np.bincount(batch.iterations)}"
    )
    deformation_backfill()


def deformation_backfill(days: int = 1000, stations: int = 50) -> None:
    epochs = synthetic_monitoring_epochs(days + 1, stations)
    pairs = [pair_epochs(epochs[0], e) for e in epochs[1:]]
    args = stack_pairs(pairs)
    ids, options = pairs[0].source.ids, AnalysisOptions(alpha=0.001)
    t0 = time.perf_counter()
    loop = [
        analyze_deformation(*(a[b] for a in args), ids=ids, options=options) for b in range(days)
    ]
    t_loop = time.perf_counter() - t0
    t0 = time.perf_counter()
    batch = analyze_deformation_batch(*args, ids=ids, options=options)
    t_batch = time.perf_counter() - t0
    results = [batch.result(b) for b in range(days)]
    t_results = time.perf_counter() - t0
    assert [r.history for r in results] == [r.history for r in loop]
    moved = np.bincount(batch.moved.sum(axis=1), minlength=3)
    print(
        f"deformation analysis, {days:,} epochs x {stations} stations (epochs with 0, 1, 2 "
        f"moved stations: {moved.tolist()}): loop {t_loop:.2f} s, batch {t_batch:.2f} s "
        f"(x{t_loop / t_batch:.1f}), batch with every DeformationResult {t_results:.2f} s "
        f"(x{t_loop / t_results:.1f})"
    )


if __name__ == "__main__":
    main()
