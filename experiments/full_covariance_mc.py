"""Monte Carlo: what ignoring cross-station correlations does to the similarity and its test.

Run: ``.venv/bin/python experiments/full_covariance_mc.py [--trials 1000]``.
A regional network of 20 stations (ECEF, about 40 km across) observed at two
independent epochs, each with the covariance of a network adjustment: anisotropic
white noise (2 mm horizontal, 6 mm vertical), a common-mode term of 3 mm (what a
datum constraint leaves: one translation error shared by every station) and a
spatially correlated field (2 mm, exponential correlation over 15 km: troposphere,
orbits). No station moves. Every trial draws both epochs, estimates the similarity
with ``covariance="full"`` and ``"blocks"``, and records each parameter's error over
its predicted sigma and the global test ``2J > chi2_{1-alpha}(3n - 7)``. Prints, per
parameter and model, the empirical sd over the predicted sd and the 95 % coverage,
then the false-alarm rate of the global test. The parameters are those of the centroid
form (the translation of the network's centroid instead of the origin's).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import numpy as np
from scipy import stats

from geodesy import estimate_similarity
from geodesy.covariance import block_diagonal, blocks_of
from geodesy.frames import ecef2enu_matrix, geodetic2ecef
from geodesy.similarity import PARAMETER_NAMES

N_STATIONS = 20
CENTROID_FORM_NAMES = ("dX_m", "dY_m", "dZ_m", *PARAMETER_NAMES[3:])
ALPHA = 0.05


def network(seed: int = 11) -> tuple[np.ndarray, np.ndarray]:
    """Station positions (n, 3), m, and one epoch's (3n, 3n) covariance, m^2."""
    rng = np.random.default_rng(seed)
    lon, lat = rng.uniform(9.8, 10.2, N_STATIONS), rng.uniform(46.0, 46.3, N_STATIONS)
    xyz = geodetic2ecef(lon, lat, rng.uniform(500, 2500, N_STATIONS))
    R = ecef2enu_matrix(lon, lat)
    white = np.swapaxes(R, 1, 2) @ np.diag([2e-3, 2e-3, 6e-3]) ** 2 @ R
    cov = block_diagonal(white)
    cov += np.kron(np.full((N_STATIONS, N_STATIONS), (3e-3) ** 2), np.eye(3))
    dist = np.linalg.norm(xyz[:, None] - xyz[None], axis=-1)
    cov += np.kron((2e-3) ** 2 * np.exp(-dist / 15e3), np.eye(3))
    return xyz, cov


@dataclass(frozen=True)
class Summary:
    """Per parameter (7,): empirical sd / predicted sd and 95 % coverage; the global
    test's rejection rate."""

    sd_ratio: np.ndarray
    coverage: np.ndarray
    false_alarms: float


def simulate(trials: int, seed: int = 2026) -> dict[str, Summary]:
    xyz, cov = network()
    L = np.linalg.cholesky(cov)
    rng = np.random.default_rng(seed)
    truth = np.array([0.01, -0.02, 0.005, 0.0, 0.0, 0.0, 0.0])  # a shift, m
    target_true = xyz + truth[:3]
    out: dict[str, Summary] = {}
    draws = [
        (
            xyz + (L @ rng.normal(size=3 * N_STATIONS)).reshape(-1, 3),
            target_true + (L @ rng.normal(size=3 * N_STATIONS)).reshape(-1, 3),
        )
        for _ in range(trials)
    ]
    blocks = blocks_of(cov)
    critical = stats.chi2.ppf(1 - ALPHA, 3 * N_STATIONS - 7)
    for model, covs in (("full", (cov, cov)), ("blocks", (blocks, blocks))):
        z, rejected = [], 0
        for src, tgt in draws:
            res = estimate_similarity(src, tgt, *covs)
            # the centroid form: a regional network's origin translation is metres of
            # rotation lever arm; the centroid's shift is what the data determine
            sigma = np.sqrt(np.diag(res.centroid_form_covariance))
            z.append((res.centroid_form_parameters - truth) / sigma)
            rejected += 2 * res.cost > critical
        zs = np.array(z)
        out[model] = Summary(
            zs.std(axis=0), (np.abs(zs) < stats.norm.ppf(0.975)).mean(axis=0), rejected / trials
        )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--trials", type=int, default=1000)
    opts = parser.parse_args()
    result = simulate(opts.trials)
    print(f"{opts.trials} trials, {N_STATIONS} stations, no deformation")
    print(f"{'parameter':<18}" + "".join(f"{m + ': sd ratio, coverage':>32}" for m in result))
    for k, name in enumerate(CENTROID_FORM_NAMES):
        cells = "".join(f"{s.sd_ratio[k]:>22.2f}{s.coverage[k]:>10.3f}" for s in result.values())
        print(f"{name:<18}{cells}")
    for model, s in result.items():
        print(f"global test at alpha = {ALPHA}, {model}: rejects {s.false_alarms:.3f}")


if __name__ == "__main__":
    main()
