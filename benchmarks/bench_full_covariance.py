"""Full-covariance benchmark: the ML similarity with (3n, 3n) covariances of both epochs.

Run: ``.venv/bin/python benchmarks/bench_full_covariance.py [--sizes 250 500 1000 2000]``.
For each N: a regional network in ECEF, both epochs with the covariance of a network
adjustment (anisotropic white noise, a common-mode term shared by all stations as a
datum constraint leaves it, smooth large-scale error patterns), a known similarity and
noise drawn from that covariance;
``estimate_similarity(method="modified_gauss_helmert")`` with the full matrices,
against the same call with their 3x3 blocks only (in the same run). Prints the time,
the peak memory of the call (tracemalloc: numpy's buffers; the inputs, made before,
are not counted), the iterations, and the time of one Cholesky factorisation of a
(3n, 3n) matrix (scipy) as the unit of cost.
"""

from __future__ import annotations

import argparse
import time
import tracemalloc

import numpy as np
import scipy.linalg
from scipy.spatial.transform import Rotation

from geodesy import estimate_similarity
from geodesy.covariance import block_diagonal, blocks_of
from geodesy.frames import ecef2enu_matrix, geodetic2ecef


def network_covariance(
    rng: np.random.Generator, lon: np.ndarray, lat: np.ndarray, xyz: np.ndarray
) -> np.ndarray:
    """A network adjustment's (3n, 3n) covariance (m^2): per-station white noise, 2-4 mm
    horizontal and three times that vertical (ENU, turned to ECEF), plus a common-mode
    term of 2 mm (what a datum constraint leaves) and 5 smooth large-scale patterns of
    1 mm (tilts and a bulge over the network: orbit and troposphere errors)."""
    n = lon.size
    R = ecef2enu_matrix(lon, lat)  # ECEF -> ENU
    sigma = rng.uniform(2e-3, 4e-3, n)[:, None] * np.array([1.0, 1.0, 3.0])
    blocks = np.swapaxes(R, 1, 2) @ (sigma[:, :, None] * np.eye(3) * sigma[:, None, :]) @ R
    cov = block_diagonal(blocks)
    cov += np.kron(np.full((n, n), (2e-3) ** 2), np.eye(3))
    u = (xyz - xyz.mean(axis=0)) / np.abs(xyz - xyz.mean(axis=0)).max()
    patterns = [u[:, 0], u[:, 1], u[:, 2], u[:, 0] * u[:, 1], u[:, 0] ** 2 + u[:, 1] ** 2]
    for p in patterns:
        mode = (p[:, None] * rng.normal(size=3)).reshape(-1) * 1e-3
        cov += np.outer(mode, mode)
    return cov


def problem(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    lon, lat = rng.uniform(5, 15, n), rng.uniform(45, 50, n)
    src = geodetic2ecef(lon, lat, rng.uniform(0, 1000, n))
    R = Rotation.from_rotvec(1e-8 * np.array([1.0, -2.0, 0.5])).as_matrix()
    tgt = (1 + 2e-9) * src @ R.T + [0.01, -0.02, 0.005]
    Vs = network_covariance(rng, lon, lat, src)
    Vt = network_covariance(rng, lon, lat, src)
    for V, x in ((Vs, src), (Vt, tgt)):
        x += (np.linalg.cholesky(V) @ rng.normal(size=3 * n)).reshape(n, 3)
    return src, tgt, Vs, Vt


def timed(fn):
    tracemalloc.start()
    t0 = time.perf_counter()
    out = fn()
    seconds = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return out, seconds, peak


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sizes", type=int, nargs="+", default=[250, 500, 1000, 2000])
    opts = parser.parse_args()
    print(
        f"{'N':>6} {'full [s]':>9} {'peak [MiB]':>11} {'iter':>5} {'blocks [s]':>11} "
        f"{'ratio':>7} {'cholesky [s]':>13} {'inputs [MiB]':>13}"
    )
    for n in opts.sizes:
        src, tgt, Vs, Vt = problem(n)
        full, t_full, peak = timed(lambda: estimate_similarity(src, tgt, Vs, Vt))  # noqa: B023
        bs, bt = blocks_of(Vs), blocks_of(Vt)
        blocks, t_blocks, _ = timed(lambda: estimate_similarity(src, tgt, bs, bt))  # noqa: B023
        t0 = time.perf_counter()
        scipy.linalg.cholesky(Vs, lower=True, check_finite=False)
        t_chol = time.perf_counter() - t0
        assert full.covariance_model == "full" and blocks.covariance_model == "blocks"
        print(
            f"{n:>6} {t_full:9.2f} {peak / 2**20:11.0f} {full.iterations:>5} {t_blocks:11.3f} "
            f"{t_full / t_blocks:7.0f} {t_chol:13.2f} {2 * Vs.nbytes / 2**20:13.0f}"
        )


if __name__ == "__main__":
    main()
