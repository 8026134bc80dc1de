"""Seed 001 sec. 7: a curved grid moved by a similarity, stereo-triangulated at both epochs.

Run: ``.venv/bin/python experiments/stereo_similarity.py [--trials 200]``.
An 11 x 11 grid on the surface z = 0.15 (x^2 - y^2) (centre at the origin), seen by two
cameras (f = 600 px) 4 units away, each turned 10 degrees towards it (the seed's "10
degrees" read as the angle of each camera; with 5 degrees each the depth sigma is 12x
the lateral one, with 10 degrees 6x, near the seed's "about 5x"); the grid is
rotated by 10 degrees about (1, 2, 3)/|.|, translated and scaled by 1.1 between the
epochs. Both epochs are triangulated optimally with their predicted 3-D covariances
(first order in sigma), then GN, GH and modified GH estimate the similarity.

Prints Table 1 (J per iteration from the identity for sigma = 1, 2, 3), the mean
iterations against sigma from the identity and from the isotropic start (Fig. 2),
the variance factor 2J/(3N - 7) of the weighted fit, and the RMS errors of rotation
(deg), translation and scale of the weighted and the isotropic estimates (Fig. 3);
writes docs/stereo_iterations.png and docs/stereo_accuracy.png.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from geodesy import ConvergenceError, estimate_similarity
from geodesy.photogrammetry import triangulate
from geodesy.photogrammetry.cameras import look_at

SEED = 2011
SIGMAS = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0)
METHODS = ("gauss_newton", "gauss_helmert", "modified_gauss_helmert")
DOCS = Path(__file__).resolve().parent.parent / "docs"
AXIS = np.array([1.0, 2.0, 3.0]) / np.sqrt(14.0)
ROTATION = Rotation.from_rotvec(np.radians(10.0) * AXIS)
TRANSLATION = np.array([0.1, -0.2, 0.15])
SCALE = 1.1


def scene():
    g = np.linspace(-1.0, 1.0, 11)
    X = np.array([[x, y, 0.15 * (x * x - y * y)] for y in g for x in g])
    half = np.radians(10.0)
    cam1 = look_at([-4.0 * np.sin(half), 0.0, -4.0 * np.cos(half)], [0.0, 0.0, 0.0], 600.0)
    cam2 = look_at([4.0 * np.sin(half), 0.0, -4.0 * np.cos(half)], [0.0, 0.0, 0.0], 600.0)
    Y = SCALE * ROTATION.apply(X) + TRANSLATION
    return X, Y, cam1, cam2


def observe(points, cam1, cam2, sigma, rng):
    p1 = cam1.project(points) + rng.normal(scale=sigma, size=(len(points), 2))
    p2 = cam2.project(points) + rng.normal(scale=sigma, size=(len(points), 2))
    t = triangulate(p1, p2, cam1, cam2, sigma_px=sigma)
    return t.points, t.covariance


def run(src, tgt, cs, ct, method, initial, **kw):
    """The result, the unconverged result at the cap, or None when the iteration diverged."""
    try:
        return estimate_similarity(src, tgt, cs, ct, method=method, initial=initial, **kw)
    except ConvergenceError as err:
        return err.result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--trials", type=int, default=200, help="trials per sigma (the seed: 1000)")
    opts = parser.parse_args()
    X, Y, cam1, cam2 = scene()
    rng = np.random.default_rng(SEED)

    print("Table 1: J per iteration from the identity (tol 0, 15 iterations at most)")
    for sigma in (1.0, 2.0, 3.0):
        src, cs = observe(X, cam1, cam2, sigma, rng)
        tgt, ct = observe(Y, cam1, cam2, sigma, rng)
        ev = np.linalg.eigvalsh(cs)
        results = {m: run(src, tgt, cs, ct, m, "identity", tol=0.0, max_iter=15) for m in METHODS}
        traces = {
            m: (r.cost_trace if r is not None else (float("nan"),)) for m, r in results.items()
        }
        ratio = np.median(np.sqrt(ev[:, 2] / ev[:, 0]))
        print(f"sigma = {sigma}: depth/lateral sigma ratio {ratio:.1f}")
        print(f"{'it':>3}" + "".join(f"{m:>24}" for m in METHODS))
        for k in range(max(len(t) for t in traces.values())):
            print(
                f"{k:>3}"
                + "".join(f"{t[k]:>24.16g}" if k < len(t) else " " * 24 for t in traces.values())
            )

    iters = {(m, s): [] for m in METHODS for s in ("identity", "isotropic")}
    diverged = {key: [] for key in iters}
    err = {
        name: {k: [] for k in ("rotation_deg", "translation", "scale")}
        for name in ("weighted", "isotropic")
    }
    variance_factor = []  # mean 2J / (3N - 7) of the weighted fit: 1 if the covariances are right
    for sigma in SIGMAS:
        vf = []
        acc = {name: {k: [] for k in ("rotation_deg", "translation", "scale")} for name in err}
        counts = {key: [] for key in iters}
        for _ in range(opts.trials):
            src, cs = observe(X, cam1, cam2, sigma, rng)
            tgt, ct = observe(Y, cam1, cam2, sigma, rng)
            for m in METHODS:
                for start in ("identity", "isotropic"):
                    r = run(src, tgt, cs, ct, m, start)
                    counts[(m, start)].append(
                        np.nan if r is None or not r.converged else r.iterations
                    )
            for name, method in (
                ("weighted", "modified_gauss_helmert"),
                ("isotropic", "isotropic"),
            ):
                r = run(src, tgt, cs, ct, method, "isotropic")
                if name == "weighted":
                    vf.append(2.0 * r.cost / (3 * len(X) - 7))
                rel = Rotation.from_matrix(r.rotation_matrix) * ROTATION.inv()
                acc[name]["rotation_deg"].append(np.degrees(rel.magnitude()))
                acc[name]["translation"].append(np.linalg.norm(r.translation - TRANSLATION))
                acc[name]["scale"].append(r.scale - SCALE)
        variance_factor.append((np.mean(vf), np.std(vf) / np.sqrt(len(vf))))
        for key, c in counts.items():
            iters[key].append(np.nanmean(c) if np.isfinite(c).any() else np.nan)
            diverged[key].append(int(np.isnan(c).sum()))
        for name in err:
            for k in err[name]:
                err[name][k].append(np.sqrt(np.mean(np.square(acc[name][k]))))

    print(
        f"\nFig. 2: mean iterations over {opts.trials} trials per sigma (converged runs;"
        " diverged or capped runs counted apart)"
    )
    print(
        f"{'sigma':>6}"
        + "".join(f"{m[:10] + '/' + s[:4]:>18}" for m in METHODS for s in ("identity", "isotropic"))
    )
    for k, sigma in enumerate(SIGMAS):
        print(
            f"{sigma:>6.1f}"
            + "".join(
                f"{iters[(m, s)][k]:>18.2f}" for m in METHODS for s in ("identity", "isotropic")
            )
        )
    print("not converged: " + ", ".join(f"{m}/{st}: {sum(diverged[(m, st)])}" for m, st in iters))
    print("\nVariance factor 2J/(3N - 7) of the weighted fit (mean +- its standard error):")
    for sigma, (mean, se) in zip(SIGMAS, variance_factor, strict=True):
        print(f"{sigma:>6.1f}{mean:>10.4f} +- {se:.4f}")
    print("\nFig. 3: RMS errors (weighted = modified GH; isotropic = closed form)")
    head = ("rot w [deg]", "rot iso", "trans w", "trans iso", "scale w", "scale iso")
    print(f"{'sigma':>6}" + "".join(f"{h:>12}" for h in head))
    for k, sigma in enumerate(SIGMAS):
        w, i = err["weighted"], err["isotropic"]
        print(
            f"{sigma:>6.1f}{w['rotation_deg'][k]:>14.5f}{i['rotation_deg'][k]:>12.5f}{w['translation'][k]:>12.5f}"
            f"{i['translation'][k]:>12.5f}{w['scale'][k]:>12.6f}{i['scale'][k]:>12.6f}"
        )

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    DOCS.mkdir(exist_ok=True)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.5), sharey=True)
    for ax, start in zip(axes, ("identity", "isotropic"), strict=True):
        for m in METHODS:
            ax.plot(SIGMAS, iters[(m, start)], "o-", label=m)
        ax.set_xlabel("sigma [px]")
        ax.set_title(f"start: {start}")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("mean iterations")
    axes[0].legend()
    fig.savefig(DOCS / "stereo_iterations.png", dpi=110, bbox_inches="tight")
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.5))
    for ax, k in zip(axes, ("rotation_deg", "translation", "scale"), strict=True):
        ax.plot(SIGMAS, err["weighted"][k], "o-", label="weighted (modified GH)")
        ax.plot(SIGMAS, err["isotropic"][k], "o--", label="isotropic")
        ax.set_xlabel("sigma [px]")
        ax.set_title(f"RMS error: {k}")
        ax.grid(alpha=0.3)
    axes[0].legend()
    fig.savefig(DOCS / "stereo_accuracy.png", dpi=110, bbox_inches="tight")
    print(f"figures: {DOCS / 'stereo_iterations.png'}, {DOCS / 'stereo_accuracy.png'}")


if __name__ == "__main__":
    main()
