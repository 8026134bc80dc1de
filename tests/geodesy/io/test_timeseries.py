"""NGL .tenv3/.txyz2 and PBO .pos readers, on real records from those services."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from geodesy import StationFileError
from geodesy.frames import ecef2enu_matrix, ecef2geodetic
from geodesy.io import detect_format, read_stations

DATA = Path(__file__).resolve().parents[3] / "data"
TENV3 = DATA / "ngl" / "COVE.tenv3"
TXYZ2 = DATA / "ngl" / "AREQ.IGS08.txyz2"
POS = DATA / "pbo" / "AB11.pos"


def test_detection() -> None:
    assert [detect_format(p) for p in (TENV3, TXYZ2, POS)] == ["tenv3", "txyz2", "pos"]


def test_tenv3_position_and_enu_covariance() -> None:
    s = read_stations(TENV3, epoch=2010.5708)
    lon, lat, h = ecef2geodetic(s.xyz)
    assert (lat[0], lon[0]) == pytest.approx((38.6235432767, -112.8438158344), abs=1e-10)  # 10 um
    assert h[0] == pytest.approx(1687.34916, abs=1e-7)  # geodetic <-> ECEF round trip of PROJ
    R = ecef2enu_matrix(lon, lat)[0]
    enu = R @ s.cov[0] @ R.T
    sig = np.sqrt(np.diag(enu))
    np.testing.assert_allclose(sig, [0.000902, 0.000992, 0.004512], rtol=1e-12)
    assert enu[0, 2] / (sig[0] * sig[2]) == pytest.approx(-0.536983, rel=1e-12)  # corr EU


def test_tenv3_wraps_longitudes(tmp_path: Path) -> None:
    line = TENV3.read_text().replace("-112.8438158344", "-268.9000000000")
    p = tmp_path / "X.tenv3"
    p.write_text(line)
    lon, _, _ = ecef2geodetic(read_stations(p, epoch=2010.5708).xyz)
    assert lon[0] == pytest.approx(91.1, abs=1e-9)


def test_txyz2_values_and_verified_correlation_order() -> None:
    s = read_stations(TXYZ2, epoch="1996-01-02")
    np.testing.assert_array_equal(
        s.xyz[0], [0.194282671387343e07, -0.580407024225066e07, -0.179689397299329e07]
    )
    sx, sy, sz = 0.120608961050910e-02, 0.285316709196457e-02, 0.105332037675780e-02
    rxy, ryz, rxz = (
        -0.724166627344838,
        0.752739252890878,
        -0.587108079681378,
    )  # as printed: xy, yz, xz
    c = s.cov[0]
    assert c[0, 1] == pytest.approx(rxy * sx * sy, rel=1e-14)
    assert c[1, 2] == pytest.approx(ryz * sy * sz, rel=1e-14)
    assert c[0, 2] == pytest.approx(rxz * sx * sz, rel=1e-14)
    # The physical check that fixed the order: in ENU the vertical dominates and the
    # components are nearly uncorrelated (AREQ, Arequipa).
    lon, lat, _ = ecef2geodetic(s.xyz)
    R = ecef2enu_matrix(lon, lat)[0]
    enu = R @ c @ R.T
    sig = np.sqrt(np.diag(enu))
    corr = enu / np.outer(sig, sig)
    assert sig[2] > 3 * max(sig[0], sig[1])
    assert np.abs(corr[np.triu_indices(3, 1)]).max() < 0.2


def test_pos_record() -> None:
    s = read_stations(POS, epoch="2006-07-21T12:00:00")
    assert s.ids == ("AB11",)
    np.testing.assert_array_equal(s.xyz[0], [-2658010.23592, -693674.79682, 5737338.58572])
    c = s.cov[0]
    assert np.sqrt(np.diag(c)) == pytest.approx([0.00407, 0.00260, 0.00736])
    assert c[0, 2] / np.sqrt(c[0, 0] * c[2, 2]) == pytest.approx(-0.677)  # Rxz
    assert s.metadata["solution"] == "suppf"


def test_time_series_need_an_epoch_and_a_record_there() -> None:
    with pytest.raises(StationFileError, match=r"needs an epoch to pick a record"):
        read_stations(TXYZ2)
    with pytest.raises(
        StationFileError,
        match=r"line 1: no record within half a day of 1995.0000; the nearest is 1996.0000",
    ):
        read_stations(TXYZ2, epoch=1995.0)


def test_several_time_series_files_make_one_network(tmp_path: Path) -> None:
    paths = []
    for k, code in enumerate(("AAA1", "AAA2", "AAA3")):
        text = TXYZ2.read_text().replace("AREQ", code).replace("0.194282671", f"0.19428{k}671")
        paths.append(tmp_path / f"{code}.txyz2")
        paths[-1].write_text(text)
    s = read_stations(paths, epoch=1996.0055)
    assert s.ids == ("AAA1", "AAA2", "AAA3")
    assert s.xyz.shape == (3, 3)
    with pytest.raises(StationFileError, match=r"station 'AAA1' also in"):
        read_stations([paths[0], paths[0]], epoch=1996.0055)


@pytest.mark.parametrize(
    ("path", "edit", "message"),
    [
        (
            TXYZ2,
            lambda t: t.replace("0.120608961050910E-02", "-0.1206089610509E-02", 1),
            r"line 2, field 'sig_x': a standard deviation must be positive",
        ),
        (
            TXYZ2,
            lambda t: t.replace("-0.724166627344838E+00", "-1.724166627344838E+00", 1),
            r"line 2, field 'corr_xy': a correlation must lie in \[-1, 1\]",
        ),
        (
            TXYZ2,
            lambda t: t.replace("0.194282671387343E+07", "x.194282671387343E+07", 1),
            r"line 2, field 'x': expected a number",
        ),
        (
            TENV3,
            lambda t: " ".join(t.split()[:20]) + "\n",
            r"line 1, field 'latitude': expected at least 23 fields, got 20",
        ),
        (TENV3, lambda t: t.replace("COVE 10JUL28", "XXXX 10JUL28"), None),
        (
            POS,
            lambda t: t.replace("4-character ID: AB11\n", ""),
            r"no '4-character ID' header line",
        ),
        (POS, lambda t: t.replace(" 0.505 -0.677", " 0.505 -1.677"), r"field 'Rxz': a correlation"),
    ],
)
def test_bad_time_series(tmp_path: Path, path: Path, edit, message: str | None) -> None:
    p = tmp_path / path.name
    p.write_text(edit(path.read_text()))
    epoch = {TXYZ2: "1996-01-02", TENV3: 2010.5708, POS: 2006.552}[path]
    if message is None:  # a plain rename is fine
        assert read_stations(p, epoch=epoch).ids == ("XXXX",)
        return
    with pytest.raises(StationFileError, match=message):
        read_stations(p, epoch=epoch)
