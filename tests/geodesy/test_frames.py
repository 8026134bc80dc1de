"""Frames: names, geodetic/ENU helpers, and the time-dependent ITRF transformations of PROJ."""

from __future__ import annotations

import numpy as np
import pytest

from geodesy import FrameError
from geodesy.frames import (
    ecef2enu_matrix,
    ecef2geodetic,
    geodetic2ecef,
    local_axes,
    normalize_frame,
    transform_frame,
)
from geodesy.pairing import pair_epochs
from geodesy.stations import StationSet

XYZ = np.array([[4.0e6, 3.0e6, 3.5e6], [4.1e6, 2.9e6, 3.4e6], [3.9e6, 3.1e6, 3.6e6]])


@pytest.mark.parametrize(
    ("name", "canonical"),
    [
        ("IGS14", "ITRF2014"),
        ("IGb08", "ITRF2008"),
        ("ITRF20", "ITRF2020"),
        ("itrf2014", "ITRF2014"),
        ("WGS84", "WGS84"),
    ],
)
def test_frame_names(name: str, canonical: str) -> None:
    assert normalize_frame(name) == canonical


def test_unknown_frame() -> None:
    with pytest.raises(FrameError, match="unknown reference frame 'ETRF2000'"):
        normalize_frame("ETRF2000")


def test_geodetic_round_trip_and_enu_rotation() -> None:
    surface = geodetic2ecef(
        np.array([10.0, -120.0, 150.0]),
        np.array([45.0, -33.0, 80.0]),
        np.array([100.0, 2000.0, -50.0]),
    )
    lon, lat, h = ecef2geodetic(surface)
    np.testing.assert_allclose(
        (lon, lat, h),
        ([10.0, -120.0, 150.0], [45.0, -33.0, 80.0], [100.0, 2000.0, -50.0]),
        atol=1e-8,
    )
    R = ecef2enu_matrix(lon, lat)
    np.testing.assert_allclose(
        R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-15
    )
    up = R[:, 2, :]  # the ellipsoidal normal: moving along it changes h only
    _, lat2, h2 = ecef2geodetic(surface + up)
    np.testing.assert_allclose(h2 - h, 1.0, atol=1e-9)
    np.testing.assert_allclose(lat2, lat, atol=1e-12)


def test_local_axes_are_enu_on_the_earth_and_the_input_axes_elsewhere() -> None:
    surface = geodetic2ecef(np.array([29.0, 29.1]), np.array([41.0, 41.1]), np.array([50.0, 0.0]))
    R, axes = local_axes(surface)
    assert axes == "enu"
    np.testing.assert_allclose(R, ecef2enu_matrix(np.array([29.0, 29.1]), np.array([41.0, 41.1])))
    wall = np.array([[-10.5, 1.0, 0.0], [10.5, 9.0, 0.0], [0.0, 5.0, 0.2]])  # a local frame, m
    R, axes = local_axes(wall)
    assert axes == "xyz"
    np.testing.assert_array_equal(R, np.broadcast_to(np.eye(3), (3, 3, 3)))
    # one station 60 km above the ellipsoid is enough to make the input non-geocentric
    assert local_axes(np.vstack([surface, surface[0] * (1 + 6e4 / 6.37e6)]))[1] == "xyz"


def test_itrf2014_to_itrf2020_matches_the_published_parameters() -> None:
    """ITRF2014 -> ITRF2020 (EPSG): T = (1.4, 0.9 + 0.1 dt, -1.4 - 0.2 dt) mm, D = 0.42 ppb,
    no rotation, dt = t - 2015 (IERS; PROJ's "+proj=helmert x=0.0014 ..." of FORMATS.md)."""
    epochs = np.array([2010.0, 2015.0, 2024.5])
    cov = np.broadcast_to(np.diag([1e-6, 2e-6, 3e-6]), (3, 3, 3))
    out, new_cov, _, how = transform_frame(XYZ, cov, None, epochs, "ITRF2014", "ITRF2020")
    dt = epochs - 2015.0
    T = np.column_stack([np.full(3, 1.4e-3), 0.9e-3 + 0.1e-3 * dt, -1.4e-3 - 0.2e-3 * dt])
    np.testing.assert_allclose(out, XYZ + T + 0.42e-9 * XYZ, rtol=0, atol=2e-6)
    np.testing.assert_allclose(new_cov, cov * (1 + 0.42e-9) ** 2, rtol=1e-8)
    assert "ITRF2014 to ITRF2020" in how


def test_epoch_is_required() -> None:
    with pytest.raises(FrameError, match="needs the epoch of every station"):
        transform_frame(
            XYZ,
            np.zeros((3, 3, 3)),
            None,
            np.array([2020.0, np.nan, 2020.0]),
            "ITRF2014",
            "ITRF2020",
        )


def test_full_covariance_is_propagated_blockwise() -> None:
    rng = np.random.default_rng(0)
    A = rng.normal(size=(9, 9))
    full = 1e-6 * (A @ A.T + 9 * np.eye(9))
    blocks = np.stack([full[3 * a : 3 * a + 3, 3 * a : 3 * a + 3] for a in range(3)])
    _, new_cov, new_full, _ = transform_frame(
        XYZ, blocks, full, np.full(3, 2020.0), "ITRF2008", "ITRF2020"
    )
    np.testing.assert_allclose(
        np.stack([new_full[3 * a : 3 * a + 3, 3 * a : 3 * a + 3] for a in range(3)]),
        new_cov,
        rtol=1e-12,
    )
    np.testing.assert_allclose(new_full, full, rtol=1e-6)  # a ppb-level Helmert barely changes it


def test_pairing_moves_the_target_into_the_source_frame() -> None:
    cov = np.broadcast_to(np.eye(3) * 1e-6, (3, 3, 3))
    ids = ("A", "B", "C")
    src = StationSet(ids, XYZ, cov, np.full(3, 2024.0), frame="ITRF2020")
    tgt = StationSet(ids, XYZ, cov, np.full(3, 2024.0), frame="IGb14")
    pair = pair_epochs(src, tgt)
    assert pair.target.frame == "ITRF2020"
    assert np.abs(pair.target.xyz - XYZ).max() > 1e-3  # millimetres moved
    assert any("moved from IGb14 to ITRF2020" in n for n in pair.notes)
    same = pair_epochs(src, StationSet(ids, XYZ, cov, np.full(3, 2024.0)), frame=None)
    assert "assumed to be in the same frame" in same.notes[0]
