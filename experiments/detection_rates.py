"""Stable-point detection on synthetic networks: detection and false-alarm rates.

Run: ``.venv/bin/python experiments/detection_rates.py [--trials 500]``. A network of
N stations (5 km across, 3 mm errors, 3x anisotropic) at two epochs related by a
small similarity; a known subset is moved by a displacement of a few sigma. For
each detection method it prints, over seeded trials, how often exactly the moved
subset was found, the rate at which moved stations were missed, the rate at which
stable stations were flagged, and the RMS of the normalised error of the moved
stations' estimated displacements ((estimate - truth) / sigma, per ENU component;
1 when the sigmas are right).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from geodesy import analyze_deformation
from geodesy.frames import ecef2enu_matrix, ecef2geodetic

SEED = 2026


@dataclass(frozen=True)
class Rates:
    detection: str
    trials: int
    exact: float  # fraction of trials with exactly the moved subset found
    missed: float  # fraction of moved stations not flagged
    false_alarm: float  # fraction of stable stations flagged
    z_rms: float  # RMS of (estimated - true displacement) / sigma over moved stations


def simulate(
    detection: str,
    *,
    trials: int,
    n: int,
    moved: int,
    shift_m: tuple[float, float, float],
    seed: int = SEED,
) -> Rates:
    rng = np.random.default_rng(seed)
    centre = 6.371e6 * np.array([0.6, 0.3, np.sqrt(0.55)])
    src_true = centre + rng.normal(scale=5e3, size=(n, 3))
    lon, lat, _ = ecef2geodetic(src_true)
    enu = ecef2enu_matrix(lon, lat)
    R = Rotation.random(2 * n, random_state=rng).as_matrix()
    cov = R @ (np.array([1.0, 1.0, 9.0])[:, None] * 9e-6 * np.swapaxes(R, 1, 2))
    cs, ct = cov[:n], cov[n:]
    tgt_true = (1 + 2e-7) * Rotation.from_rotvec([2e-8, -1e-8, 3e-8]).apply(src_true) + [
        0.01,
        0.0,
        -0.02,
    ]
    moved_idx = np.arange(moved)
    shift_ecef = np.einsum("nji,j->ni", enu[moved_idx], np.asarray(shift_m))  # ENU -> ECEF
    tgt_true[moved_idx] += shift_ecef
    ids = [f"S{i:02d}" for i in range(n)]
    exact = missed = false = 0
    z2 = []
    for _ in range(trials):
        src = src_true + np.einsum(
            "nij,nj->ni", np.linalg.cholesky(cs), rng.standard_normal((n, 3))
        )
        tgt = tgt_true + np.einsum(
            "nij,nj->ni", np.linalg.cholesky(ct), rng.standard_normal((n, 3))
        )
        r = analyze_deformation(src, tgt, cs, ct, ids=ids, detection=detection)
        found = {ids.index(s) for s in r.moved_ids}
        exact += found == set(moved_idx)
        missed += len(set(moved_idx) - found)
        false += len(found - set(moved_idx))
        for a in moved_idx:
            rec = r.stations[a]
            if rec.moved:
                z2.append(((rec.displacement_enu_m - np.asarray(shift_m)) / rec.sigma_enu_m) ** 2)
    z_rms = float(np.sqrt(np.mean(z2))) if z2 else float("nan")
    return Rates(
        detection,
        trials,
        exact / trials,
        missed / (trials * moved),
        false / (trials * (n - moved)),
        z_rms,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--trials", type=int, default=500)
    opts = parser.parse_args()
    shift = (0.025, -0.020, 0.050)  # E, N, U in m: about 4-6 sigma of the displacement
    print(f"moved stations shifted by E/N/U = {shift} m; sigma 3 mm (9 mm along the long axis)")
    print(
        f"{'detection':<14}{'N':>4}{'moved':>6}{'trials':>7}{'exact':>8}{'missed':>8}"
        f"{'false alarm':>12}{'z rms':>7}"
    )
    for detection, n in (("exclusion", 30), ("robust", 30), ("combinatorial", 10)):
        r = simulate(detection, trials=opts.trials, n=n, moved=3, shift_m=shift)
        print(
            f"{r.detection:<14}{n:>4}{3:>6}{r.trials:>7}{r.exact:>8.3f}{r.missed:>8.3f}"
            f"{r.false_alarm:>12.4f}{r.z_rms:>7.2f}"
        )


if __name__ == "__main__":
    main()
