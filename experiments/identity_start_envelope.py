"""From how far do the iterations converge when started at the identity?

Run: ``.venv/bin/python experiments/identity_start_envelope.py``. For each method,
scale and rotation angle, 10 seeded 8-station networks (5 km across, on the
Earth's surface, 5 mm errors 5x larger along a random direction) are estimated
from the identity and from the isotropic start (each as one
``estimate_similarity_batch`` of the 10 networks); a failure is an error or a
rotation more than 1e-8 from the isotropic-start optimum. Prints
``failures / mean iterations`` per cell.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from geodesy import EstimationOptions, SimilarityBatch, estimate_similarity_batch
from geodesy.rotation import RAD2MAS

ANGLES_RAD = (0.0, 0.3, 1.0, 2.0, 3.0)
SCALES = (1.0, 1.3)
TRIALS = 10


def _covariances(rng: np.random.Generator, n: int) -> np.ndarray:
    R = Rotation.random(n, random_state=rng).as_matrix()
    return R @ (np.array([1.0, 1.0, 25.0])[:, None] * 25e-6 * np.swapaxes(R, 1, 2))


def _network(seed: int, angle: float, scale: float, centre_m: float):
    rng = np.random.default_rng(seed)
    direction = rng.normal(size=3)
    centre = centre_m * direction / np.linalg.norm(direction)
    src_true = centre + rng.normal(scale=5e3, size=(8, 3))
    axis = rng.normal(size=3)
    rot = Rotation.from_rotvec(angle * axis / np.linalg.norm(axis))
    tgt_true = scale * rot.apply(src_true) + rng.normal(size=3)
    cs, ct = _covariances(rng, 8), _covariances(rng, 8)

    def draw(points: np.ndarray, cov: np.ndarray) -> np.ndarray:
        noise = rng.standard_normal(points.shape)
        return points + np.einsum("nij,nj->ni", np.linalg.cholesky(cov), noise)

    return draw(src_true, cs), draw(tgt_true, ct), cs, ct


def cell(method: str, angle: float, scale: float, centre_m: float) -> str:
    """The ``TRIALS`` networks of a cell as one batch from each start."""
    src, tgt, cs, ct = (
        np.stack(a)
        for a in zip(*(_network(s, angle, scale, centre_m) for s in range(TRIALS)), strict=True)
    )
    ref = estimate_similarity_batch(src, tgt, cs, ct, options=EstimationOptions(method=method))
    run = estimate_similarity_batch(
        src,
        tgt,
        cs,
        ct,
        options=EstimationOptions(method=method, initial="identity", max_iter=200),
    )
    failures, iterations = 0, []
    for k in range(TRIALS):
        if run.errors[k] is not None or np.abs(_rotation(run, k) - _rotation(ref, k)).max() > 1e-8:
            failures += 1
        else:
            iterations.append(int(run.iterations[k]))
    mean = f"{np.mean(iterations):.0f}" if iterations else "-"
    return f"{failures}/{mean}"


def _rotation(batch: SimilarityBatch, k: int) -> np.ndarray:
    """The rotation matrix of problem ``k`` (its rotation vector is in mas)."""
    return Rotation.from_rotvec(batch.parameters[k, 3:6] / RAD2MAS).as_matrix()


def main() -> None:
    for label, centre_m in (("on the Earth's surface", 6.371e6), ("centred at the origin", 0.0)):
        print(f"networks {label}: failures / mean iterations out of {TRIALS}")
        print(f"{'method':<24}{'scale':>6} " + "".join(f"{a:>9.1f}" for a in ANGLES_RAD))
        for method in ("gauss_newton", "gauss_helmert", "modified_gauss_helmert"):
            for scale in SCALES:
                cells = "".join(f"{cell(method, a, scale, centre_m):>9}" for a in ANGLES_RAD)
                print(f"{method:<24}{scale:>6.1f} {cells}")
        print()


if __name__ == "__main__":
    main()
