"""Synthetic two-epoch networks with a known similarity, for the tests."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation


@dataclass(frozen=True)
class Network:
    """A synthetic two-epoch network with a known similarity (m, m^2)."""

    source_true: np.ndarray
    target_true: np.ndarray
    source_cov: np.ndarray
    target_cov: np.ndarray
    scale: float
    rotvec_rad: np.ndarray
    translation: np.ndarray


def random_covariances(
    rng: np.random.Generator, n: int, sigma_m: float, ratio: float
) -> np.ndarray:
    """``n`` SPD covariances: random orientation, sigma ``sigma_m`` across, ``ratio`` x along."""
    R = Rotation.random(n, random_state=rng).as_matrix()
    d = np.array([1.0, 1.0, ratio**2]) * sigma_m**2
    return R @ (d[:, None] * np.swapaxes(R, 1, 2))


def make_network(
    rng: np.random.Generator,
    *,
    n: int = 10,
    spread_m: float = 5e3,
    sigma_m: float = 5e-3,
    anisotropy: float = 5.0,
    scale: float = 1.0 + 3e-6,
    rotvec_rad: np.ndarray | None = None,
    translation: np.ndarray | None = None,
) -> Network:
    """Stations on the Earth's surface near a random point, and their transformed copy."""
    lat, lon = rng.uniform(-1.2, 1.2), rng.uniform(-np.pi, np.pi)
    centre = 6.371e6 * np.array([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)])
    src = centre + rng.normal(scale=spread_m, size=(n, 3))
    w = rng.normal(scale=2e-7, size=3) if rotvec_rad is None else np.asarray(rotvec_rad)
    t = rng.normal(scale=1.0, size=3) if translation is None else np.asarray(translation)
    tgt = scale * Rotation.from_rotvec(w).apply(src) + t
    return Network(
        src,
        tgt,
        random_covariances(rng, n, sigma_m, anisotropy),
        random_covariances(rng, n, sigma_m, anisotropy),
        scale,
        w,
        t,
    )


def perturb(rng: np.random.Generator, points: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """Points plus one draw of N(0, cov) per station."""
    L = np.linalg.cholesky(cov)
    return points + np.einsum("nij,nj->ni", L, rng.standard_normal(points.shape))


def regional_batch(rng: np.random.Generator, B: int, n: int):
    """B regional networks (ECEF), each moved by its own small similarity, anisotropic noise."""
    centre = np.array([4.2e6, 2.3e6, 4.2e6])
    src = centre + rng.normal(scale=3e4, size=(B, n, 3))
    rot = Rotation.from_rotvec(rng.normal(scale=1e-6, size=(B, 3))).as_matrix()
    scale = 1 + rng.normal(scale=1e-6, size=(B, 1, 1))
    tgt = scale * np.einsum("bij,bnj->bni", rot, src) + rng.normal(scale=0.1, size=(B, 1, 3))
    R = Rotation.random(B * n, random_state=rng).as_matrix().reshape(B, n, 3, 3)
    sig = rng.uniform(2e-3, 6e-3, size=(B, n, 1)) * np.array([1.0, 1.0, 3.0])
    cov = R @ (sig[..., None] ** 2 * np.eye(3)) @ np.swapaxes(R, -1, -2)
    tgt = tgt + np.einsum("bnij,bnj->bni", np.linalg.cholesky(2 * cov), rng.normal(size=(B, n, 3)))
    return src, tgt, cov, cov.copy()
