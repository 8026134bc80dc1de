"""How many significant digits of J stay fixed after convergence, by size of the motion?

Run: ``.venv/bin/python experiments/cost_digits.py``. For each case, J from the
2nd iteration on (tol=0, 15 iterations at most) for GN, GH and modified GH is
pooled and its relative spread turned into digits. The residual
``e = d - (S - I) x - tau`` keeps ``16 - log10(|d| / |e|)`` digits: a motion much
larger than the noise costs digits however well the arithmetic is arranged.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from geodesy import ConvergenceError, estimate_similarity

CASES = {
    "1 cm shift": ([0.0, 0.0, 0.0], 1.0, [0.01, -0.005, 0.002]),
    "~7 m motion (1e-7 rad, 1 ppm)": ([1e-7, 2e-7, -1e-7], 1 + 1e-6, [0.3, -0.5, 0.8]),
    "1 arcsec, 1 ppm, 100 m": ([4.8e-6, 0.0, 0.0], 1 + 1e-6, [100.0, 0.0, 0.0]),
    "26 deg, scale 1.2 (2900 km)": ([0.2, -0.4, 0.1], 1.2, [0.3, -0.5, 0.8]),
}


def network(rotvec, scale, translation, seed: int = 11, n: int = 15):
    """15 stations, 5 km across at the Earth's surface, 5 mm errors (5x along one axis)."""
    rng = np.random.default_rng(seed)
    src = 6.371e6 * np.array([0.6, 0.3, np.sqrt(0.55)]) + rng.normal(scale=5e3, size=(n, 3))
    tgt = scale * Rotation.from_rotvec(rotvec).apply(src) + translation
    R = Rotation.random(2 * n, random_state=rng).as_matrix()
    cov = R @ (np.array([1.0, 1.0, 25.0])[:, None] * 25e-6 * np.swapaxes(R, 1, 2))
    noise = np.einsum("nij,nj->ni", np.linalg.cholesky(cov), rng.standard_normal((2 * n, 3)))
    return src + noise[:n], tgt + noise[n:], cov[:n], cov[n:]


def main() -> None:
    print(f"{'case':<36}{'stable digits of J':>20}")
    for label, (rotvec, scale, translation) in CASES.items():
        args = network(np.asarray(rotvec), scale, np.asarray(translation))
        costs = []
        for method in ("gauss_newton", "gauss_helmert", "modified_gauss_helmert"):
            try:
                r = estimate_similarity(*args, method=method, tol=0.0, max_iter=15)
            except ConvergenceError as err:
                r = err.result
            costs += r.cost_trace[2:]
        spread = np.ptp(costs) / np.mean(costs)
        digits = 16.0 if spread == 0 else -np.log10(spread)
        print(f"{label:<36}{digits:>20.1f}")


if __name__ == "__main__":
    main()
