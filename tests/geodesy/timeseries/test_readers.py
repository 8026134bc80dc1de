"""Series readers on real files of every format; LHAS in three formats against each other."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from geodesy import StationFileError
from geodesy.covariance import cov_from_sigma_corr
from geodesy.frames import ecef2enu_matrix, ecef2geodetic
from geodesy.timeseries import detect_series_format, read_series, write_series

DATA = Path(__file__).resolve().parents[3] / "data" / "timeseries"

REAL = [  # file, format, station, records, first epoch, sorted note
    ("LHAS.tenv3", "tenv3", "LHAS", 3631, 1995.3795, False),
    ("MXTM.NA.tenv3", "tenv3", "MXTM", 548, 2017.4534, False),
    ("P156.pbo.final_igs08.pos", "pos", "P156", 3196, 2006.4342, False),
    ("LHAS.tenv", "tenv", "LHAS", 400, 1995.3795, False),
    ("LHAS.series", "series", "LHAS", 400, 1995.3796, False),
    ("USUD.icd.final_igs08.pos.neu", "neu", "USUD", 393, 1999.0014, True),
    ("yell.xyz", "xyz", "yell", 400, 1992.6243, False),
    ("P403.pbo.nam08.csv", "gage", "P403", 400, 2005.7000, False),
]


@pytest.mark.parametrize(("name", "fmt", "station", "n", "first", "sorted_"), REAL)
def test_real_files(name: str, fmt: str, station: str, n: int, first: float, sorted_: bool) -> None:
    path = DATA / name
    assert detect_series_format(path) == fmt
    s = read_series(path)
    assert (s.format, s.station, len(s)) == (fmt, station, n)
    assert s.epochs[0] == pytest.approx(first, abs=1e-4)
    assert np.all(np.diff(s.epochs) > 0)
    sig = np.median(s.sigma_enu_m, axis=0)
    assert np.all(sig > 2e-4) and np.all(sig < 0.02)  # metres: 0.2 mm to 2 cm
    assert sig[2] > sig[:2].max()  # the vertical is the noisiest
    np.testing.assert_array_less(np.linalg.eigvalsh(s.cov_enu_m2)[:, 0], np.inf)
    assert any("sorted" in note for note in s.notes) is sorted_


def test_pos_values_as_printed() -> None:
    s = read_series(DATA / "P156.pbo.final_igs08.pos")
    # 20060608 120000: dN -0.12280 dE 0.06265 dU 0.00276, Sn Se Su 0.00106 0.00081 0.00290 ...
    np.testing.assert_array_equal(s.enu_m[0], [0.06265, -0.12280, 0.00276])
    np.testing.assert_allclose(s.reference_xyz_m, [-2728552.76567, -4059578.57836, 4080378.74254])
    assert s.frame == "ITRF08" and s.epochs[0] == pytest.approx(2006 + (158 + 0.5) / 365)


def test_lhas_in_three_formats() -> None:
    """tenv and tenv3 are NGL's one solution: they agree to 0.05 mm; JPL's series is another
    solution: horizontally it follows NGL's to 3 mm RMS (NGL's early vertical is noisier)."""
    tenv3, tenv, jpl = (read_series(DATA / f) for f in ("LHAS.tenv3", "LHAS.tenv", "LHAS.series"))
    np.testing.assert_array_equal(tenv.epochs, tenv3.epochs[:400])
    np.testing.assert_allclose(tenv.enu_m, tenv3.enu_m[:400], rtol=0, atol=5e-5)
    np.testing.assert_allclose(tenv.cov_enu_m2, tenv3.cov_enu_m2[:400], rtol=0, atol=2e-11)
    days = lambda s: np.array([d.date() for d in s.datetimes])  # noqa: E731
    _, i, j = np.intersect1d(days(tenv3), days(jpl), return_indices=True)
    assert len(i) > 380
    d = tenv3.enu_m[i] - jpl.enu_m[j]
    rms = np.sqrt(np.mean((d - d.mean(axis=0)) ** 2, axis=0))
    assert np.all(rms[:2] < 3e-3)
    for k in range(2):
        assert np.corrcoef(tenv3.enu_m[i, k], jpl.enu_m[j, k])[0, 1] > 0.97
    assert any("correlations outside [-1, 1]" in n for n in jpl.notes)


def test_raw_xyz_correlation_order() -> None:
    """XY, XZ, YZ gives YELL the usual ENU covariance; XY, YZ, XZ would not."""
    s = read_series(DATA / "yell.xyz")
    sd = np.sqrt(np.diag(s.cov_enu_m2[0]))
    np.testing.assert_allclose(sd * 1e3, [3.47, 3.21, 10.06], atol=0.01)
    corr = s.cov_enu_m2[0] / np.outer(sd, sd)
    assert np.abs(corr[np.triu_indices(3, 1)]).max() < 0.3
    xyz = np.array([[-1224452.3988, -2689216.1028, 5633638.2677]])
    lon, lat, _ = ecef2geodetic(xyz)
    R = ecef2enu_matrix(lon, lat)[0]
    other = cov_from_sigma_corr(
        np.array([[0.0035, 0.0055, 0.0090]]), np.array([[0.2274, -0.7014, -0.4730]])
    )[0]
    wrong = R @ other @ R.T
    assert wrong[0, 1] / np.sqrt(wrong[0, 0] * wrong[1, 1]) < -0.5


def test_csv_round_trip(tmp_path: Path) -> None:
    for name in ("P156.pbo.final_igs08.pos", "LHAS.tenv"):
        s = read_series(DATA / name)
        write_series(s, tmp_path / "s.csv")
        back = read_series(tmp_path / "s.csv")
        assert back.format == "csv" and back.station == s.station and back.frame == s.frame
        np.testing.assert_array_equal(back.epochs, s.epochs)
        np.testing.assert_array_equal(back.enu_m, s.enu_m)
        np.testing.assert_array_equal(back.cov_enu_m2, s.cov_enu_m2)
        if s.reference_xyz_m is None:
            assert back.reference_xyz_m is None
        else:
            np.testing.assert_array_equal(back.reference_xyz_m, s.reference_xyz_m)


def test_gage_csv_values_as_printed() -> None:
    """P403: line 14 ``2005-09-14,7.43, 8.65, 2.37, 1.85, 1.34, 5.6, repro,`` (N, E, U and
    their sigmas, mm); the header's reference position and frame."""
    s = read_series(DATA / "P403.pbo.nam08.csv")
    np.testing.assert_allclose(s.enu_m[1], [8.65e-3, 7.43e-3, 2.37e-3], rtol=1e-15)
    np.testing.assert_allclose(s.sigma_enu_m[1], [1.34e-3, 1.85e-3, 5.6e-3], rtol=1e-15)
    assert s.lines[1] == 14 and s.frame == "NAM08" and s.notes == ()
    lon, lat, h = ecef2geodetic(s.reference_xyz_m[None])
    np.testing.assert_allclose([lat[0], lon[0], h[0]], [48.0623223017, -124.1408746693, 284.67725])
    np.testing.assert_array_equal(s.cov_enu_m2[1], np.diag(s.sigma_enu_m[1] ** 2))


def _cut(tmp_path: Path, keep: list[int]) -> Path:
    """P403 with only the columns ``keep`` of its header and records (a cut-down file)."""
    lines = (DATA / "P403.pbo.nam08.csv").read_text().splitlines()
    out = lines[:11]
    for line in lines[11:]:
        parts = line.split(",")
        out.append(",".join(parts[k] for k in keep) + ",")
    path = tmp_path / "P403.cut.csv"
    path.write_text("\n".join(out) + "\n")
    return path


def test_gage_csv_cut_down_says_so(tmp_path: Path) -> None:
    full = read_series(DATA / "P403.pbo.nam08.csv")
    no_sigma = read_series(_cut(tmp_path, [0, 1, 2, 3, 7]))
    np.testing.assert_array_equal(no_sigma.enu_m, full.enu_m)
    np.testing.assert_allclose(no_sigma.sigma_enu_m[0], [1e-3, 1e-3, 1.0])
    assert len(no_sigma.notes) == 3 and "no East Std. Deviation column: 1 mm" in no_sigma.notes[0]
    horizontal = read_series(_cut(tmp_path, [0, 1, 2, 4, 5]))
    np.testing.assert_array_equal(horizontal.enu_m[:, :2], full.enu_m[:, :2])
    np.testing.assert_array_equal(horizontal.enu_m[:, 2], 0.0)
    assert horizontal.notes == ("P403: no Vertical column: up taken as 0 with a 1 m sigma.",)
    with pytest.raises(StationFileError, match="no East column"):
        read_series(_cut(tmp_path, [0, 1, 3]), "gage")


def _edited(tmp_path: Path, name: str, line: int, old: str, new: str) -> Path:
    lines = (DATA / name).read_text().splitlines()
    assert old in lines[line - 1]
    lines[line - 1] = lines[line - 1].replace(old, new, 1)
    out = tmp_path / name
    out.write_text("\n".join(lines) + "\n")
    return out


@pytest.mark.parametrize(
    ("name", "line", "old", "new", "message"),
    [
        ("LHAS.tenv", 3, "0.009757", "0.0x9757", r"line 3, field 'east': expected a number"),
        (
            "LHAS.tenv",
            4,
            "0.002362",
            "-0.002362",
            r"line 4, field 'sig_e': negative standard deviation",
        ),
        ("LHAS.tenv", 5, "0.218765", "1.218765", r"line 5, field 'corr_eu': correlation 1.218765"),
        (
            "LHAS.tenv",
            6,
            "LHAS",
            "XXXX",
            r"line 6, field 'site': station 'XXXX' in a file of 'LHAS'",
        ),
        ("LHAS.tenv", 7, "95MAY25", "95MAY24", None),  # the MJD decides the day: not a duplicate
        (
            "yell.xyz",
            3,
            "1992-08-18T12:00:00",
            "1992-08-17T12:00:00",
            r"two records of the same epoch \(lines 2 and 3\)",
        ),
        (
            "yell.xyz",
            3,
            "1992-08-18T12:00:00",
            "1992-08-18T25:00:00",
            r"line 3, field 'datetime': not a date",
        ),
        (
            "P156.pbo.final_igs08.pos",
            38,
            "20060608 120000",
            "20060608 126000",
            r"line 38, field 'YYYYMMDD': not a date: '20060608 126000'",
        ),
        (
            "P403.pbo.nam08.csv",
            15,
            "7.06",
            "7.O6",
            r"line 15, field 'North \(mm\)': expected a number",
        ),
        (
            "P403.pbo.nam08.csv",
            16,
            "2005-09-16",
            "2005-09-31",
            r"line 16, field 'Date': not a date",
        ),
        (
            "P403.pbo.nam08.csv",
            17,
            "1.56",
            "-1.56",
            r"line 17, field 'North Std. Deviation': negative standard deviation",
        ),
        (
            "USUD.icd.final_igs08.pos.neu",
            40,
            "1999.0041 1999   2",
            "1999.0041 1999 366",
            r"line 40, field 'doy': day of year 366 is not a day of 1999",
        ),
    ],
)
def test_bad_records(
    tmp_path: Path, name: str, line: int, old: str, new: str, message: str | None
) -> None:
    path = _edited(tmp_path, name, line, old, new)
    if message is None:
        read_series(path)
        return
    with pytest.raises(StationFileError, match=message):
        read_series(path)


def test_unknown_and_empty(tmp_path: Path) -> None:
    p = tmp_path / "x.txt"
    p.write_text("hello world\n")
    with pytest.raises(StationFileError, match="series format is not recognised"):
        read_series(p)
    p.write_text("# only a comment\n")
    with pytest.raises(StationFileError, match="no data records"):
        read_series(p)
    with pytest.raises(StationFileError, match="unknown series format 'col'"):
        read_series(DATA / "LHAS.tenv", format="col")
