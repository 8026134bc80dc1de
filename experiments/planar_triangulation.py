"""Seed 000 sec. 7: an 11 x 11 planar grid seen by two cameras (f = 600 px, sigma = 2 px).

Run: ``.venv/bin/python experiments/planar_triangulation.py [--trials 200]``. Prints
Table 1 (general, planar first approximation, planar exact, plane known) and
Table 2 (plane known; plane unknown: homography by FNS on the Sampson error and
by exact reprojection minimisation), each as the mean (and standard deviation over
the trials) of the RMS reprojection error e (px), its theoretical expectation, the
normalised N e^2 / sigma^2 and the 3-D error D (world units). Writes
docs/planar_triangulation.png (one trial's reconstruction, seen edge-on).

The seed does not give the scene; here the plane is tilted 30 degrees, 10 units in
front of cameras 2 units apart (images about 500 px wide).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from geodesy.photogrammetry import (
    estimate_homography,
    homography_from_plane,
    triangulate,
    triangulate_planar,
)
from geodesy.photogrammetry.cameras import look_at

SIGMA_PX = 2.0
SEED = 2026
DOCS = Path(__file__).resolve().parent.parent / "docs"


def scene():
    tilt = np.radians(30.0)
    normal = np.array([0.0, -np.sin(tilt), -np.cos(tilt)])  # facing the cameras
    u = np.array([1.0, 0.0, 0.0])
    v = np.cross(normal, u)
    g = np.linspace(-2.0, 2.0, 11)
    X = np.array([a * u + b * v for b in g for a in g])
    cam1 = look_at([-1.0, 0.0, -10.0], [0.0, 0.0, 0.0], 600.0)
    cam2 = look_at([1.0, 0.0, -10.0], [0.0, 0.0, 0.0], 600.0)
    return X, normal, 0.0, cam1, cam2  # the plane passes through the origin: (n, X) = 0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--trials", type=int, default=200)
    opts = parser.parse_args()
    X, normal, distance, cam1, cam2 = scene()
    n = len(X)
    H = homography_from_plane(normal, distance, cam1, cam2)
    p1, p2 = cam1.project(X), cam2.project(X)
    rng = np.random.default_rng(SEED)
    rows: dict[str, list[tuple[float, float]]] = {
        k: []
        for k in (
            "general",
            "planar, first approximation",
            "planar, exact (plane known)",
            "plane unknown, FNS (Sampson)",
            "plane unknown, exact",
        )
    }
    example = None
    for trial in range(opts.trials):
        q1 = p1 + rng.normal(scale=SIGMA_PX, size=p1.shape)
        q2 = p2 + rng.normal(scale=SIGMA_PX, size=p2.shape)
        results = {
            "general": triangulate(q1, q2, cam1, cam2),
            "planar, first approximation": triangulate_planar(
                q1, q2, cam1, cam2, H, first_approximation=True
            ),
            "planar, exact (plane known)": triangulate_planar(q1, q2, cam1, cam2, H),
        }
        for label, method in (
            ("plane unknown, FNS (Sampson)", "fns"),
            ("plane unknown, exact", "exact"),
        ):
            fit = estimate_homography(q1, q2, method=method)
            results[label] = triangulate_planar(q1, q2, cam1, cam2, fit.matrix)
        for label, t in results.items():
            D = float(np.sqrt(np.mean(np.sum((t.points - X) ** 2, axis=1))))
            rows[label].append((t.rms_reprojection_px, D))
        if trial == 0:
            example = results
    expected = {
        "general": SIGMA_PX,
        "planar, first approximation": float("nan"),
        "planar, exact (plane known)": SIGMA_PX * np.sqrt(2.0),
        "plane unknown, FNS (Sampson)": float("nan"),
        "plane unknown, exact": SIGMA_PX * np.sqrt((2 * n - 8) / n),
    }
    dof = {"general": n, "planar, exact (plane known)": 2 * n, "plane unknown, exact": 2 * n - 8}
    print(f"N = {n} points, sigma = {SIGMA_PX} px, {opts.trials} trials (mean +- sd)")
    print(f"{'':32}{'e [px]':>16}{'expected':>10}{'N e^2/s^2':>18}{'dof':>6}{'3-D error D':>22}")
    for label, vals in rows.items():
        a = np.array(vals)
        chi = n * a[:, 0] ** 2 / SIGMA_PX**2
        print(
            f"{label:32}{a[:, 0].mean():>9.5f} +-{a[:, 0].std():.3f}{expected[label]:>10.5f}"
            f"{chi.mean():>11.1f} +-{chi.std():5.1f}{dof.get(label, float('nan')):>6.0f}"
            f"{a[:, 1].mean():>13.5f} +-{a[:, 1].std():.4f}"
        )
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    side = np.cross(normal, [1.0, 0.0, 0.0])
    for label, colour in (("general", "tab:red"), ("planar, exact (plane known)", "tab:blue")):
        P = example[label].points
        ax.plot(P @ side, P @ normal, ".", color=colour, label=label, ms=4)
    ax.axhline(distance, color="k", lw=0.8, label="the plane")
    ax.set_xlabel("along the plane")
    ax.set_ylabel("distance from the plane")
    ax.set_title("One trial seen edge-on (sigma = 2 px)")
    ax.legend()
    DOCS.mkdir(exist_ok=True)
    fig.savefig(DOCS / "planar_triangulation.png", dpi=110, bbox_inches="tight")
    print(f"figure: {DOCS / 'planar_triangulation.png'}")


if __name__ == "__main__":
    main()
