"""The exported PROJ pipeline reproduces the transformation through pyproj."""

from __future__ import annotations

import numpy as np
import pytest
from pyproj import Transformer

from geodesy import estimate_similarity
from tests.networks import make_network, perturb

ATOL_M = 1e-6  # 1 micrometre


def _apply(pipeline: str, points: np.ndarray) -> np.ndarray:
    tr = Transformer.from_pipeline(pipeline)
    return np.column_stack(tr.transform(*points.T, errcheck=True))


def test_round_trip_istanbul(istanbul) -> None:
    src, tgt = istanbul
    r = estimate_similarity(src.xyz, tgt.xyz, src.cov, tgt.cov)
    np.testing.assert_allclose(
        _apply(r.to_proj_pipeline(), src.xyz), r.transform(src.xyz), rtol=0, atol=ATOL_M
    )


@pytest.mark.parametrize(
    ("rotvec", "scale"),
    [([0.3, -0.2, 0.6], 1.7), ([1e-5, 2e-5, -3e-5], 1 - 4e-6), ([2.0, 0.5, -1.0], 0.6)],
)
def test_round_trip_large_rotation(rotvec, scale) -> None:
    rng = np.random.default_rng(2)
    net = make_network(
        rng,
        n=10,
        rotvec_rad=np.asarray(rotvec),
        scale=scale,
        translation=np.array([1e5, -2e4, 3e3]),
    )
    src = perturb(rng, net.source_true, net.source_cov)
    tgt = perturb(rng, net.target_true, net.target_cov)
    r = estimate_similarity(src, tgt, net.source_cov, net.target_cov)
    np.testing.assert_allclose(
        _apply(r.to_proj_pipeline(), src), r.transform(src), rtol=0, atol=ATOL_M
    )


def test_proj_angles_are_not_rotation_vector_components() -> None:
    """At ECEF scale, reading rx, ry, rz as PROJ's +exact angles would cost millimetres."""
    rng = np.random.default_rng(3)
    net = make_network(rng, n=10, rotvec_rad=np.array([2e-6, -3e-6, 4e-6]))
    r = estimate_similarity(net.source_true, net.target_true, net.source_cov, net.target_cov)
    rx, ry, rz = r.rotation_vector_mas * 1e-3  # mas -> arcsec
    tx, ty, tz = r.translation
    naive = (
        f"+proj=helmert +x={tx!r} +y={ty!r} +z={tz!r} +rx={rx!r} +ry={ry!r} +rz={rz!r} "
        f"+s={r.scale_change_ppb * 1e-3!r} +convention=position_vector +exact"
    )
    gap = np.abs(_apply(naive, net.source_true) - r.transform(net.source_true)).max()
    assert gap > 1e-5  # the difference is real ...
    exact = np.abs(
        _apply(r.to_proj_pipeline(), net.source_true) - r.transform(net.source_true)
    ).max()
    assert exact < ATOL_M  # ... and the exported pipeline does not have it
