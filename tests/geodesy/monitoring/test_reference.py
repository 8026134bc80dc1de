"""Reference models (geodesy.monitoring.reference): the mean and the trajectory of each
station over a training window, where they expect it later, and with what covariance."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from geodesy.exceptions import InputShapeError, StationFileError
from geodesy.frames import ecef2enu_matrix, geodetic2ecef
from geodesy.io import read_sinex
from geodesy.monitoring import (
    ReferenceModel,
    SolutionReference,
    TrainingWindow,
    VelocityTable,
    expected_track,
    fit_reference,
)
from geodesy.stations import StationSet
from tests.sinex_text import random_cov, sinex_text

LON, LAT = np.array([10.0, 10.1, 10.2]), np.array([45.0, 45.05, 44.95])
XYZ = geodetic2ecef(LON, LAT, np.array([300.0, 350.0, 420.0]))
R = ecef2enu_matrix(LON, LAT)  # ECEF -> ENU per station
IDS = ("A", "B", "C")


def _epochs(
    t: np.ndarray,
    enu_of_t,
    sigma_enu_m: np.ndarray,
    rng: np.random.Generator | None = None,
    ids: tuple[str, ...] = IDS,
) -> list[StationSet]:
    """One station set per epoch: the ENU motion ``enu_of_t(t) -> (3, 3)`` plus noise."""
    cov = np.swapaxes(R, 1, 2) @ (sigma_enu_m**2 * np.eye(3)) @ R
    out = []
    for tk in t:
        enu = enu_of_t(tk)
        if rng is not None:
            enu = enu + rng.standard_normal((3, 3)) * sigma_enu_m
        xyz = XYZ + np.einsum("nji,nj->ni", R, enu)
        keep = [k for k, s in enumerate(IDS) if s in ids]
        out.append(StationSet(tuple(ids), xyz[keep], cov[keep], np.full(len(keep), tk)))
    return out


def _line(v_mm_per_yr: np.ndarray, t0: float = 2020.0):
    return lambda t: 1e-3 * v_mm_per_yr * (t - t0)


def test_the_mean_of_static_data_and_its_covariance() -> None:
    rng = np.random.default_rng(1)
    sigma = np.array([2e-3, 2e-3, 5e-3])
    training = _epochs(2020.0 + np.arange(50) / 365.25, lambda t: np.zeros((3, 3)), sigma, rng)
    model = fit_reference(training, "mean")
    (ref,) = model.at([2024.0])
    assert ref.ids == IDS
    enu_err = np.einsum("nij,nj->ni", R, ref.xyz - XYZ)
    predicted_sd = np.sqrt(np.einsum("nij,njk,nlk->nil", R, ref.cov, R).diagonal(axis1=1, axis2=2))
    # the mean of 50 epochs: sigma / sqrt(50), and the error within 4 of those
    assert np.all(predicted_sd >= sigma / np.sqrt(50) * (1 - 1e-9))
    assert np.all(np.abs(enu_err) < 4 * predicted_sd)


def test_a_noise_free_trajectory_is_predicted_exactly_and_survives_json() -> None:
    v = np.array([[12.0, -30.0, 2.0], [-5.0, 8.0, 0.0], [25.0, 25.0, -3.0]])

    def motion(t):
        season = 1e-3 * np.array([1.0, 0.5, 4.0]) * np.sin(2 * np.pi * (t - 2020.0) + 0.3)
        return _line(v)(t) + season

    t = 2020.0 + np.arange(0, 800, 3) / 365.25
    model = fit_reference(_epochs(t, motion, np.full(3, 1e-3)), "trajectory", noise="white")
    later = np.array([2023.0, 2025.5])
    expected = XYZ + np.einsum("nji,nj->ni", R, motion(2025.5))
    np.testing.assert_allclose(model.at(later)[1].xyz, expected, atol=1e-7)
    again = ReferenceModel.from_dict(json.loads(json.dumps(model.as_dict())))
    for a, b in zip(model.at(later), again.at(later), strict=True):
        np.testing.assert_array_equal(a.xyz, b.xyz)
        np.testing.assert_array_equal(a.cov, b.cov)
    velocity, _ = model.stations[0].velocity_enu_mm_per_yr  # type: ignore[union-attr]
    np.testing.assert_allclose(velocity, v[0], atol=1e-6)


def test_the_prediction_covariance_is_that_of_the_errors() -> None:
    """Monte Carlo (white noise, 120 trials): the error of a prediction 2 years past the
    training window, in units of its predicted sigma, has unit variance."""
    rng = np.random.default_rng(7)
    sigma = np.array([1.5e-3, 1.5e-3, 4e-3])
    t = 2020.0 + np.arange(0, 400, 4) / 365.25
    v = np.array([[10.0, -4.0, 1.0], [0.0, 3.0, -2.0], [-8.0, 8.0, 0.0]])
    truth = XYZ + np.einsum("nji,nj->ni", R, _line(v)(2023.1))
    z = []
    for _ in range(120):
        model = fit_reference(_epochs(t, _line(v), sigma, rng), "trajectory", noise="white")
        (ref,) = model.at([2023.1])
        err = np.einsum("nij,nj->ni", R, ref.xyz - truth)
        sd = np.sqrt(np.einsum("nij,njk,nlk->nil", R, ref.cov, R).diagonal(axis1=1, axis2=2))
        z.append(err / sd)
    z = np.array(z).ravel()  # 1,080 standardised errors
    assert np.mean(z**2) == pytest.approx(1.0, abs=0.15)


def test_too_little_training_data_is_no_model_with_how_little() -> None:
    rng = np.random.default_rng(3)
    t = 2020.0 + np.arange(0, 500, 5) / 365.25
    epochs = _epochs(t, _line(np.zeros((3, 3))), np.full(3, 1e-3), rng)
    # C is in only 6 epochs of the window, over 25 days
    epochs = [e if k < 6 else _drop(e, "C") for k, e in enumerate(epochs)]
    model = fit_reference(epochs, "trajectory", noise="white")
    assert model.ids == ("A", "B")
    assert model.no_model["C"] == (
        "6 epochs over 0.07 yr in the training window; the trajectory needs 10 over 1 yr"
    )
    assert fit_reference(epochs[:2], "mean").no_model["A"].endswith("the mean needs 3")


def _drop(sset: StationSet, station: str) -> StationSet:
    return sset.subset(tuple(s for s in sset.ids if s != station))


def test_training_window_text() -> None:
    w = TrainingWindow.parse("2015-01-01/2016-12-31")  # an end date: the whole day
    assert (w.start, w.end) == (2015.0, 2017.0)
    assert w.contains(2015.0) and w.contains(2016.999) and not w.contains(2017.001)
    assert TrainingWindow.parse("2015.0/2016.5").end == 2016.5  # a decimal year as it is
    with pytest.raises(ValueError, match="start < end"):
        TrainingWindow.parse("2017-01-01/2015-01-01")
    with pytest.raises(ValueError, match="START/END"):
        TrainingWindow.parse("2015-01-01")


def _velocity_sinex(tmp_path, velocities_m_per_yr: np.ndarray | None) -> str:
    """A SINEX of the three stations at 2024.0 with their velocities and a random full
    covariance (positions and velocities correlated)."""
    rng = np.random.default_rng(11)
    p = 18 if velocities_m_per_yr is not None else 9
    cov = random_cov(rng, p, scale=1e-6)
    text = sinex_text(["AAAA", "BBBB", "CCCC"], XYZ, cov, velocities=velocities_m_per_yr)
    path = tmp_path / "vel.snx"
    path.write_text(text)
    return str(path)


def test_supplied_velocities_propagate_positions_and_covariance(tmp_path) -> None:
    v_enu = np.array([[12.0, -30.0, 2.0], [-5.0, 8.0, 0.0], [25.0, 25.0, -3.0]]) * 1e-3
    v_xyz = np.einsum("nji,nj->ni", R, v_enu)
    solution = read_sinex(_velocity_sinex(tmp_path, v_xyz))
    reference = SolutionReference(solution)
    t0 = solution.estimates[0].ref_epoch  # the solution's epoch, 2024.0 + 12 h
    assert t0 is not None
    later = reference.at([t0 + 2.5])[0]
    np.testing.assert_allclose(later.xyz, XYZ + 2.5 * v_xyz, atol=1e-9)
    assert np.all(np.diff(np.linalg.eigvalsh(later.cov), axis=1) >= 0)  # still a covariance
    found = reference.velocities_enu_mm_per_yr()
    np.testing.assert_allclose(found["AAAA"][0], 1e3 * v_enu[0], atol=1e-9)
    # the sigma from the file's own VELX/VELY/VELZ block, rotated to E, N, U
    assert solution.covariance is not None
    cvv = solution.covariance[3:6, 3:6]
    np.testing.assert_allclose(
        found["AAAA"][1], 1e3 * np.sqrt(np.diag(R[0] @ cvv @ R[0].T)), rtol=1e-6
    )
    with pytest.raises(InputShapeError, match="sites without VELX/VELY/VELZ: AAAA A, BBBB A"):
        SolutionReference(read_sinex(_velocity_sinex(tmp_path, None)))


def _velocity_csv(tmp_path, lines: list[str], name: str = "vel.csv") -> str:
    header = (
        "station,x_m,y_m,z_m,sx_m,sy_m,sz_m,rxy,rxz,ryz,epoch,"
        "ve_mm_per_yr,vn_mm_per_yr,vu_mm_per_yr,se_mm_per_yr,sn_mm_per_yr,su_mm_per_yr"
    )
    path = tmp_path / name
    path.write_text("\n".join([header, *lines]) + "\n")
    return str(path)


def test_a_velocity_table_propagates_as_the_equivalent_sinex(tmp_path) -> None:
    """A table's positions (2 mm at 2024.0014) and E, N, U velocities with sigmas, and
    a SINEX of the same numbers (no position-velocity correlation; Cvv rotated to
    ECEF): the same expected positions and covariances at any epoch."""
    v_enu = np.array([[12.0, -30.0, 2.0], [-5.0, 8.0, 0.0], [25.0, 25.0, -3.0]])
    s_enu = np.array([[0.2, 0.3, 0.9], [0.1, 0.1, 0.5], [0.4, 0.2, 1.1]])
    t0 = 2024.0 + 0.5 / 366  # the SINEX's 24:001:43200
    rows = [
        ",".join(
            [
                sid,
                *(repr(float(x)) for x in XYZ[k]),
                "0.002",
                "0.002",
                "0.002",
                "0",
                "0",
                "0",
                repr(t0),
            ]
            + [repr(float(v)) for v in (*v_enu[k], *s_enu[k])]
        )
        for k, sid in enumerate(("AAAA", "BBBB", "CCCC"))
    ]
    table = VelocityTable.read(_velocity_csv(tmp_path, rows))
    cov = np.zeros((18, 18))
    for k in range(3):
        cov[6 * k : 6 * k + 3, 6 * k : 6 * k + 3] = 4e-6 * np.eye(3)
        cov[6 * k + 3 : 6 * k + 6, 6 * k + 3 : 6 * k + 6] = (
            R[k].T @ np.diag((1e-3 * s_enu[k]) ** 2) @ R[k]
        )
    v_xyz = 1e-3 * np.einsum("nji,nj->ni", R, v_enu)
    path = tmp_path / "vel.snx"
    path.write_text(sinex_text(["AAAA", "BBBB", "CCCC"], XYZ, cov, velocities=v_xyz))
    solution = SolutionReference(read_sinex(path))
    for t in (t0 - 3.0, t0, t0 + 7.25):
        (a,), (b,) = table.at([t]), solution.at([t])
        np.testing.assert_allclose(a.xyz, b.xyz, rtol=0, atol=1e-8)  # SINEX digits: nm
        np.testing.assert_allclose(a.cov, b.cov, rtol=1e-9, atol=1e-18)
    found = table.velocities_enu_mm_per_yr()
    np.testing.assert_array_equal(found["BBBB"][0], v_enu[1])
    np.testing.assert_array_equal(found["BBBB"][1], s_enu[1])
    np.testing.assert_allclose(solution.velocities_enu_mm_per_yr()["BBBB"][1], s_enu[1], rtol=1e-6)


def test_a_bad_velocity_table_names_line_and_field(tmp_path) -> None:
    good = "A,4000000,700000,4900000,0.002,0.002,0.002,0,0,0,2024.0,1,2,3,0.1,0.1,0.5"
    for bad, fragment in [
        (good.replace(",2024.0,", ",,"), "line 3, field 'epoch': A: no epoch"),
        (good.replace(",0.5", ",0"), "line 3, field 'su_mm_per_yr': A: a velocity sigma"),
        (good.replace(",1,2,", ",1,x,"), "line 3, field 'vn_mm_per_yr': expected a finite"),
    ]:
        path = _velocity_csv(tmp_path, [good.replace("A,", "B,", 1), bad])
        with pytest.raises(StationFileError, match=re.escape(fragment)):
            VelocityTable.read(path)
    plain = tmp_path / "plain.csv"
    plain.write_text(
        "station,x_m,y_m,z_m,sx_m,sy_m,sz_m,rxy,rxz,ryz\n" + good[: good.index(",2024.0")] + "\n"
    )
    with pytest.raises(StationFileError, match=r"line 1: missing column\(s\) \['epoch', 've_mm"):
        VelocityTable.read(str(plain))


def test_expected_track_is_the_reference_at_each_epoch(tmp_path) -> None:
    """One station's expected offsets and sigmas (ENU at its first expected position):
    the model's own prediction, a solution's positions from three propagations (exact:
    linear positions, quadratic covariance), a reference epoch's constant position."""
    t = np.linspace(2020.0, 2023.0, 37)
    v = np.array([[12.0, -30.0, 2.0], [-5.0, 8.0, 0.0], [25.0, 25.0, -3.0]])
    rng = np.random.default_rng(5)
    training = _epochs(t[:25], _line(v), np.array([1e-3, 1e-3, 3e-3]), rng)
    model = fit_reference(training, "trajectory", noise="white")
    v_xyz = 1e-3 * np.einsum("nji,nj->ni", R, v)
    solution = SolutionReference(read_sinex(_velocity_sinex(tmp_path, v_xyz)))
    for reference, station in ((model, "B"), (solution, "BBBB"), (training[0], "B")):
        track = expected_track(reference, station, t)
        assert track is not None
        sets = [reference] * len(t) if isinstance(reference, StationSet) else reference.at(t)
        k = sets[0].ids.index(station)
        xyz = np.stack([s.xyz[k] for s in sets])
        cov = np.stack([s.cov[k] for s in sets])
        np.testing.assert_allclose(track.origin_xyz_m, xyz[0], rtol=0, atol=1e-6)
        np.testing.assert_allclose(track.offset_m, (xyz - xyz[0]) @ R[1].T, rtol=0, atol=1e-6)
        sigma = np.sqrt(np.einsum("ij,qjk,ik->qi", R[1], cov, R[1]))
        np.testing.assert_allclose(track.sigma_m, sigma, rtol=1e-3, atol=1e-9)
    assert expected_track(model, "nope", t) is None
    assert expected_track(solution, "B", t) is None
