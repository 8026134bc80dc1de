"""The station CSV reader: the sample files, and clear errors for bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from geodesy import StationFileError
from geodesy.io import CSV_COLUMNS, read_station_csv

HEADER = ",".join(CSV_COLUMNS)
GOOD = "A,1000.0,2000.0,3000.0,1e-6,0,0,2e-6,0,3e-6"


def _write(tmp_path: Path, *lines: str) -> Path:
    p = tmp_path / "stations.csv"
    p.write_text("\n".join(lines) + "\n")
    return p


def test_sample_file(tmp_path: Path) -> None:
    s = read_station_csv(Path(__file__).parents[3] / "data" / "istanbul_1997-10.csv")
    assert s.ids == ("IST1", "IST2", "IST3", "IST4", "IST5")
    np.testing.assert_array_equal(s.xyz[0], [4233187.8344, 2308228.6785, 4161469.1229])
    np.testing.assert_allclose(
        s.cov[1], np.array([[234, 83, 136], [83, 97, 58], [136, 58, 245]]) * 1e-8
    )
    assert s.epochs[0] == pytest.approx(
        1997 + (31 + 28 + 31 + 30 + 31 + 30 + 31 + 31 + 30 + 14) / 365
    )


def test_columns_in_any_order_comments_and_decimal_year(tmp_path: Path) -> None:
    p = _write(
        tmp_path,
        "# a comment",
        "epoch,z_m,y_m,x_m,station,cov_zz_m2,cov_yz_m2,cov_yy_m2,cov_xz_m2,cov_xy_m2,cov_xx_m2,extra",
        "2020.5,3,2,1,B,3e-6,0,2e-6,0,0,1e-6,ignored",
    )
    s = read_station_csv(p)
    np.testing.assert_array_equal(s.xyz, [[1, 2, 3]])
    np.testing.assert_allclose(np.diag(s.cov[0]), [1e-6, 2e-6, 3e-6])
    assert s.epochs[0] == 2020.5


@pytest.mark.parametrize(
    ("lines", "message"),
    [
        (
            ("station,x_m,y_m,z_m", "A,1,2,3"),
            r"line 1: missing column\(s\) \['sx_m'.*expected station,x_m",
        ),
        ((HEADER,), "no station lines"),
        (
            (HEADER, GOOD, "B,1000.0,abc,3000.0,1e-6,0,0,2e-6,0,3e-6"),
            r"line 3, field 'y_m': expected a finite number, got 'abc'",
        ),
        (
            (HEADER, GOOD, "B,1000.0,,3000.0,1e-6,0,0,2e-6,0,3e-6"),
            r"line 3, field 'y_m': expected a finite number, got an empty field",
        ),
        ((HEADER, GOOD, "B,1000.0"), r"line 3, field 'y_m': .* \(or too few fields\)"),
        # a longer line was read with its first field as an index, every value a column off
        ((HEADER, "# c", GOOD + ",9"), r"line 3: 11 fields, the header has 10\."),
        ((HEADER, GOOD, 'B,1000.0,"2000.0,3000.0'), r"line 3: a quoted field .* never closed"),
        ((HEADER, "# c", GOOD, GOOD), r"line 4, field 'station': duplicate station id 'A'"),
        (
            (HEADER, GOOD, "C,1,2,3,1e-6,0,0,-2e-6,0,3e-6"),
            r"station 1 \('C'\) is not positive semi-definite",
        ),
        ((HEADER + ",epoch", GOOD + ",15/10/1997"), r"line 2, field 'epoch': expected an ISO date"),
        ((HEADER, " ,1,2,3,1e-6,0,0,2e-6,0,3e-6"), r"line 2, field 'station': empty id"),
    ],
)
def test_bad_files_name_line_and_field(tmp_path: Path, lines, message: str) -> None:
    with pytest.raises(StationFileError, match=message):
        read_station_csv(_write(tmp_path, *lines))


def test_missing_and_empty_files(tmp_path: Path) -> None:
    with pytest.raises(StationFileError, match="cannot be read"):
        read_station_csv(tmp_path / "nope.csv")
    with pytest.raises(StationFileError, match="empty"):
        read_station_csv(_write(tmp_path, ""))


def test_sigma_correlation_variant(tmp_path: Path) -> None:
    p = _write(
        tmp_path,
        "station,x_m,y_m,z_m,sx_m,sy_m,sz_m,rxy,rxz,ryz",
        "A,1,2,3,0.001,0.002,0.004,0.5,-0.25,0.1",
    )
    s = read_station_csv(p)
    c = s.cov[0]
    assert c[0, 0] == 1e-6 and c[1, 1] == 4e-6 and c[2, 2] == 16e-6
    assert c[0, 1] == pytest.approx(0.5 * 0.001 * 0.002) and c[0, 2] == pytest.approx(
        -0.25 * 0.001 * 0.004
    )
    assert c[1, 2] == pytest.approx(0.1 * 0.002 * 0.004)
    with pytest.raises(StationFileError, match=r"line 2, field 'rxz': a correlation must lie"):
        read_station_csv(
            _write(
                tmp_path,
                "station,x_m,y_m,z_m,sx_m,sy_m,sz_m,rxy,rxz,ryz",
                "A,1,2,3,0.001,0.002,0.004,0.5,-1.25,0.1",
            )
        )


def test_write_read_is_bit_exact(tmp_path: Path) -> None:
    from geodesy.io import write_station_csv

    rng = np.random.default_rng(3)
    original = read_station_csv(Path(__file__).parents[3] / "data" / "istanbul_1998-03.csv")
    noisy = type(original)(
        original.ids,
        original.xyz + rng.normal(size=(5, 3)) * 1e-3 / 3,
        original.cov * np.pi,
        original.epochs,
    )
    write_station_csv(noisy, tmp_path / "rt.csv")
    back = read_station_csv(tmp_path / "rt.csv")
    np.testing.assert_array_equal(back.xyz, noisy.xyz)
    np.testing.assert_array_equal(back.cov, noisy.cov)
    np.testing.assert_array_equal(back.epochs, noisy.epochs)
