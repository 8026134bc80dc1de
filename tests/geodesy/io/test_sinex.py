"""SINEX reader: a real AUSPOS/Bernese file, the format's variants, and clear errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from geodesy import StationFileError, estimate_similarity
from geodesy.io import read_station_csv, read_stations, write_sinex
from geodesy.io.sinex import format_sinex_epoch, parse_sinex_epoch, read_sinex
from geodesy.pairing import pair_epochs
from tests.sinex_text import random_cov, sinex_text

DATA = Path(__file__).resolve().parents[3] / "data"
AUSPOS = DATA / "sinex" / "auspos_str1_excerpt.snx"
BKG = DATA / "sinex" / "BKG08457.SNX"  # SINEX 0.05, GPS week 845 (1996-03)
COE = DATA / "sinex" / "COE08827.SNX"  # SINEX 1.00, GPS week 882 (1996-12)
XYZ_M = np.array([[4.0e6, 3.0e6, 3.5e6], [4.01e6, 2.99e6, 3.49e6], [3.99e6, 3.01e6, 3.51e6]])
CODES = ["AAAA", "BBBB", "CCCC"]


def _write(tmp_path: Path, text: str, name: str = "t.snx") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


# --- the real file -----------------------------------------------------------------------


def test_real_auspos_values_as_printed() -> None:
    s = read_stations(AUSPOS)
    assert s.ids == ("ALIC", "BRDW", "CEDU", "CNWD")
    np.testing.assert_array_equal(
        s.xyz[0], [-4052052.96884358, 4212835.95074131, -2545104.26632942]
    )
    np.testing.assert_array_equal(
        s.xyz[3], [-4474017.04941117, 2684779.36812352, -3656940.52024367]
    )
    # sigmas: the file's STD_DEV column, to its 6 printed digits
    np.testing.assert_allclose(
        np.sqrt(np.diag(s.cov[1])), [0.147360e-2, 0.107203e-2, 0.118932e-2], rtol=5e-6
    )
    # a correlation inside a station and one across stations, from MATRIX_ESTIMATE L COVA
    assert s.cov[0, 0, 1] / np.sqrt(s.cov[0, 0, 0] * s.cov[0, 1, 1]) == pytest.approx(
        -0.12446803211099e-5 / np.sqrt(0.18313251758458e-5 * 0.16261047203566e-5), rel=1e-13
    )
    assert s.full_cov[11, 9] == 0.10243317304501e-05 == s.full_cov[9, 11]
    assert s.epochs[0] == pytest.approx(2025 + (332 + 43200 / 86400) / 365)
    assert s.metadata["statistics"]["VARIANCE FACTOR"] == 2.542769992487420  # full exponent
    assert s.metadata["domes"]["ALIC"] == "50137M001"
    assert s.notes == ()  # STD_DEV agrees with the covariance, header count matches


def test_real_geodepy_malformed_file_is_rejected(tmp_path: Path) -> None:
    """GeodePy's STR1AUSPOS_new.SNX starts with a Python list repr instead of a header."""
    bad = _write(tmp_path, "['*-----', '+FILE/REFERENCE']*---\n+SITE/ID\n-SITE/ID\n%ENDSNX\n")
    with pytest.raises(StationFileError, match=r"line 1: not a SINEX file"):
        read_sinex(bad)


def _std_dev_and_sigma(path: Path) -> tuple[np.ndarray, np.ndarray]:
    solution = read_sinex(path)
    printed = np.array([e.std_dev for e in solution.estimates])
    return printed, np.sqrt(np.diag(solution.covariance))


def test_real_version_005_layout() -> None:
    """BKG08457.SNX (IfAG, Bernese 4.0, GPS week 845): SINEX 0.05, read on blanks."""
    s = read_stations(BKG)
    assert s.metadata["version"] == "0.05"
    assert s.ids == (
        "ANKR", "METS", "BRUS", "KOSG", "GRAZ", "MATE", "HERS",
        "MADR", "ONSA", "POTS", "REYK", "WETT", "ZWEN",
    )  # fmt: skip
    # values as printed ('.41219485842170E+07', no leading zero), unit 'M' taken as metres
    np.testing.assert_array_equal(s.xyz[0], [4121948.5842170, 2652187.9728088, 4069023.6622593])
    np.testing.assert_array_equal(s.xyz[7, 1], -360329.11959499)  # MADR STAY, negative
    assert s.epochs[0] == pytest.approx(1996 + (79 + 43184 / 86400) / 366)  # 96:080:43184
    assert s.full_cov.shape == (39, 39)
    # matrix lines: the first element, and one of the last line (row 39, columns 37-39)
    assert s.full_cov[0, 0] == 0.10229693657125e-05
    assert s.full_cov[38, 37] == 0.43239190149952e-06 == s.full_cov[37, 38]
    np.linalg.cholesky(s.full_cov)
    # the covariance is the one STD_DEV describes (8 printed digits)
    printed, sigma = _std_dev_and_sigma(BKG)
    np.testing.assert_allclose(sigma, printed, rtol=5e-8)
    assert s.notes == ()


def test_real_version_100_layout() -> None:
    """COE08827.SNX (CODE, Bernese 4.1, GPS week 882): SINEX 1.00, fixed columns."""
    s = read_stations(COE)
    assert s.metadata["version"] == "1.00" and len(s) == 37
    np.testing.assert_array_equal(s.xyz[0], [4121948.58482513, 2652187.96254889, 4069023.64555811])
    assert s.full_cov.shape == (111, 111)
    assert s.metadata["statistics"]["VARIANCE FACTOR(S)"] == 0.2160999937e-02
    printed, sigma = _std_dev_and_sigma(COE)
    np.testing.assert_allclose(sigma, printed, rtol=5e-5)  # STD_DEV has 5 digits
    assert s.notes == ()


def _bkg_lines() -> list[str]:
    return BKG.read_text().splitlines()


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        # a field lost from an ESTIMATE line: named by the first field that is missing
        (
            lambda t: t.replace(
                "96:080:43184 M    2  .41219485842170E+07", "96:080:43184 M  .41219485842170E+07", 1
            ),
            r"line 157, block SOLUTION/ESTIMATE, field 'STD_DEV': SINEX 0.05 lines of this "
            r"block hold 10 blank-separated fields \(INDEX TYPE .* STD_DEV\); this one has 9",
        ),
        (
            lambda t: t.replace(".10114195E-02", "1.0114195E-02x", 1),
            r"line 157, block SOLUTION/ESTIMATE, field 'STD_DEV': expected a number",
        ),
        (
            lambda t: t.replace(
                "     2     1  .58232756085234E-06  .42383421090258E-06",
                "     2     1  .58232756085234E-06  .42383421090258E-06 1.0E-06 1.0E-06",
                1,
            ),
            r"line 243, block SOLUTION/MATRIX_ESTIMATE L COVA, field 'PARA2\+2': more than "
            r"three values",
        ),
        (
            lambda t: t.replace(
                "     2     1  .58232756085234E-06", "     2     3  .58232756085234E-06", 1
            ),
            r"line 243, .* element \(2, 3\) is not in the L triangle",
        ),
        (
            lambda t: t.replace(
                " ANKR  A    1 P 96:077:00000 96:083:86369 96:080:43184",
                " ANKR  A    1 P 96:077:00000 96:083:86369",
                1,
            ),
            r"line 140, block SOLUTION/EPOCHS, field 'MEAN_EPOCH'",
        ),
        (
            lambda t: t.replace("%=SNX 0.05", "%=SNX 0.03", 1),
            r"line 1: unsupported SINEX version '0.03'",
        ),
    ],
    ids=["missing-field", "bad-number", "four-values", "wrong-triangle", "epochs", "version"],
)
def test_version_005_errors_name_line_and_field(tmp_path: Path, edit, message: str) -> None:
    text = edit(BKG.read_text())
    assert text != BKG.read_text()
    with pytest.raises(StationFileError, match=message):
        read_stations(_write(tmp_path, text))


# --- epochs ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "year"),
    [
        ("24:001:00000", 2024.0),  # not a day late
        ("50:001:00000", 2050.0),
        ("51:001:00000", 1951.0),
        ("2024:001:00000", 2024.0),
        ("1997:365:43200", 1997 + 364.5 / 365),
        ("24:366:86400", 2025.0),
    ],
)
def test_epochs(text: str, year: float) -> None:
    assert parse_sinex_epoch(text) == pytest.approx(year, abs=1e-12)


def test_unset_epoch_and_round_trip() -> None:
    assert parse_sinex_epoch("00:000:00000") is None
    for t in ("97:288:00000", "23:365:86399", "00:001:00001"):
        assert format_sinex_epoch(parse_sinex_epoch(t)) == t


# --- variants of the format --------------------------------------------------------------


@pytest.mark.parametrize("storage", ["L", "U"])
@pytest.mark.parametrize("kind", ["COVA", "CORR", "INFO"])
def test_matrix_storage_and_kinds(tmp_path: Path, storage: str, kind: str) -> None:
    rng = np.random.default_rng(4)
    cov = random_cov(rng, 9)
    s = read_stations(_write(tmp_path, sinex_text(CODES, XYZ_M, cov, storage=storage, kind=kind)))
    np.testing.assert_allclose(s.full_cov, cov, rtol=1e-12 if kind != "INFO" else 1e-10)
    np.testing.assert_allclose(s.cov[1], cov[3:6, 3:6], rtol=1e-10)
    np.testing.assert_allclose(s.xyz, XYZ_M, rtol=0, atol=1e-7)


def test_indices_refer_to_estimate_order_not_station_order(tmp_path: Path) -> None:
    """A troposphere parameter at index 4, between two sites, shifts the matrix indices."""
    rng = np.random.default_rng(5)
    cov = random_cov(rng, 9)
    lines = sinex_text(CODES, XYZ_M, cov).splitlines()
    start, stop = _line(lines, "+SOLUTION/ESTIMATE"), _line(lines, "-SOLUTION/ESTIMATE")
    est = lines[start + 1 : stop]
    trop = "     4 TROTOT AAAA  A    1 24:001:43200 m    2  2.40000000000000E+00 1.00000E-02"
    est = [f" {i + 1:5d}" + ln[6:] for i, ln in enumerate([*est[:3], trop, *est[3:]])]
    full = np.zeros((10, 10))
    order = [0, 1, 2, 4, 5, 6, 7, 8, 9]
    full[np.ix_(order, order)] = cov
    full[3, 3] = 1e-4
    matrix = [
        f" {r + 1:5d} {c0 + 1:5d} "
        + " ".join(f"{full[r, c]:21.14E}" for c in range(c0, min(c0 + 3, r + 1)))
        for r in range(10)
        for c0 in range(0, r + 1, 3)
    ]
    text = [
        *lines[: start + 1],
        *est,
        "-SOLUTION/ESTIMATE",
        "+SOLUTION/MATRIX_ESTIMATE L COVA",
        *matrix,
        "-SOLUTION/MATRIX_ESTIMATE L COVA",
        "%ENDSNX",
    ]
    s = read_stations(_write(tmp_path, "\n".join(text) + "\n"))
    np.testing.assert_allclose(s.full_cov, cov, rtol=1e-12)
    assert "header announces 9 estimates, SOLUTION/ESTIMATE has 10" in s.notes[0]


def test_std_dev_mismatch_is_reported(tmp_path: Path) -> None:
    cov = random_cov(np.random.default_rng(6), 9)
    text = sinex_text(CODES, XYZ_M, cov).splitlines()
    i = next(k for k, ln in enumerate(text) if ln[7:11] == "STAY")
    text[i] = text[i][:69] + f"{2 * np.sqrt(cov[1, 1]):11.5E}"
    s = read_stations(_write(tmp_path, "\n".join(text) + "\n"))
    assert any("STD_DEV" in n and "STAY AAAA" in n for n in s.notes)


def test_statistics_any_numeric_format(tmp_path: Path) -> None:
    cov = random_cov(np.random.default_rng(7), 9)
    stats = {
        "VARIANCE FACTOR": "0.104523518849428E+01",
        "NUMBER OF OBSERVATIONS": "123456",
        "SAMPLING INTERVAL (SECONDS)": "30.0D+00",
    }
    s = read_stations(_write(tmp_path, sinex_text(CODES, XYZ_M, cov, statistics=stats)))
    assert s.metadata["statistics"] == {
        "VARIANCE FACTOR": 1.04523518849428,
        "NUMBER OF OBSERVATIONS": 123456.0,
        "SAMPLING INTERVAL (SECONDS)": 30.0,
    }


def test_segment_chosen_by_epoch(tmp_path: Path) -> None:
    """A site with two solution numbers: the one valid at the requested epoch is taken."""
    codes = ["AAAA", "AAAA", "BBBB", "CCCC"]
    xyz = np.vstack([XYZ_M[0], XYZ_M[0] + 0.05, XYZ_M[1], XYZ_M[2]])
    segs = [
        ("20:001:00000", "22:100:00000"),
        ("22:100:00001", "00:000:00000"),
        ("20:001:00000", "00:000:00000"),
        ("20:001:00000", "00:000:00000"),
    ]
    cov = np.kron(np.eye(4), np.eye(3)) * 1e-6
    path = _write(tmp_path, sinex_text(codes, xyz, cov, solns=["1", "2", "1", "1"], segments=segs))
    early = read_stations(path, epoch="2021-06-01")
    late = read_stations(path, epoch=2023.0)
    np.testing.assert_allclose(late.xyz[0] - early.xyz[0], [0.05, 0.05, 0.05], atol=1e-8)
    assert early.metadata["solution_numbers"]["AAAA"] == "1"
    assert any("solution number 2 taken" in n for n in late.notes)
    with pytest.raises(
        StationFileError, match=r"site AAAA A has solutions \['1', '2'\]; 0 of them"
    ):
        read_stations(path, epoch=2019.0)


def test_velocity_propagation(tmp_path: Path) -> None:
    rng = np.random.default_rng(8)
    vel = rng.normal(scale=0.02, size=(3, 3))
    cov = random_cov(rng, 18, scale=1e-6)
    path = _write(tmp_path, sinex_text(CODES, XYZ_M, cov, velocities=vel, epoch="10:001:00000"))
    s = read_stations(path, epoch=2020.0)
    dt = 10.0
    np.testing.assert_allclose(s.xyz, XYZ_M + vel * dt, rtol=0, atol=1e-8)
    # Jacobian of x(t) = x0 + v dt: [I, dt I] on each (position, velocity) sextet
    J = np.zeros((9, 18))
    for a in range(3):
        J[3 * a : 3 * a + 3, 6 * a : 6 * a + 3] = np.eye(3)
        J[3 * a : 3 * a + 3, 6 * a + 3 : 6 * a + 6] = dt * np.eye(3)
    np.testing.assert_allclose(s.full_cov, J @ cov @ J.T, rtol=1e-10)
    assert np.all(s.epochs == 2020.0)
    at_ref = read_stations(path)
    np.testing.assert_allclose(at_ref.xyz, XYZ_M, rtol=0, atol=1e-8)


def test_frame_from_file_reference(tmp_path: Path) -> None:
    cov = random_cov(np.random.default_rng(9), 9)
    path = _write(tmp_path, sinex_text(CODES, XYZ_M, cov, frame="IGS20"))
    assert read_stations(path).frame == "IGS20"
    with pytest.raises(StationFileError, match="the file is in IGS20, but frame='ITRF2014'"):
        read_stations(path, frame="ITRF2014")


# --- round trips and end to end ----------------------------------------------------------


def test_write_read_round_trip(tmp_path: Path) -> None:
    real = read_stations(AUSPOS)
    write_sinex(real, tmp_path / "rt.snx")
    back = read_stations(tmp_path / "rt.snx")
    assert back.ids == real.ids
    np.testing.assert_allclose(back.xyz, real.xyz, rtol=1e-14, atol=0)  # 15 printed digits
    np.testing.assert_allclose(back.full_cov, real.full_cov, rtol=1e-14, atol=0)
    np.testing.assert_allclose(back.epochs, real.epochs, atol=1 / (86400 * 365))  # 1 s


def test_istanbul_from_sinex_equals_from_csv() -> None:
    def estimate(a, b):
        p = pair_epochs(a, b)
        return estimate_similarity(p.source.xyz, p.target.xyz, p.source.cov, p.target.cov)

    snx = estimate(
        read_stations(DATA / "sinex" / "istanbul_1997-10.snx"),
        read_stations(DATA / "sinex" / "istanbul_1998-03.snx"),
    )
    csv = estimate(
        read_station_csv(DATA / "istanbul_1997-10.csv"),
        read_station_csv(DATA / "istanbul_1998-03.csv"),
    )
    np.testing.assert_array_equal(snx.parameters, csv.parameters)
    assert snx.cost == csv.cost


# --- bad files ---------------------------------------------------------------------------


def _good() -> list[str]:
    return sinex_text(CODES, XYZ_M, random_cov(np.random.default_rng(1), 9)).splitlines()


def _line(lines: list[str], prefix: str) -> int:
    return next(k for k, ln in enumerate(lines) if ln.startswith(prefix))


def _mutations():
    def truncated(ls):
        return ls[: _line(ls, "+SOLUTION/MATRIX") + 3]

    def no_end(ls):
        return [ln for ln in ls if ln != "-SOLUTION/ESTIMATE"]

    def no_endsnx(ls):
        return ls[:-1]

    def index_out_of_range(ls):
        k = _line(ls, "-SOLUTION/MATRIX") - 1
        return [*ls[:k], "    12     1  1.00000000000000E-06", *ls[k:]]

    def wrong_triangle(ls):
        k = _line(ls, "-SOLUTION/MATRIX") - 1
        return [*ls[:k], "     2     3  1.00000000000000E-06", *ls[k:]]

    def non_numeric(ls):
        k = _line(ls, "+SOLUTION/ESTIMATE") + 2
        return [*ls[:k], ls[k][:47] + "   not a number here  " + ls[k][69:], *ls[k + 1 :]]

    def bad_unit(ls):
        k = _line(ls, "+SOLUTION/ESTIMATE") + 1
        return [*ls[:k], ls[k][:40] + "mm  " + ls[k][44:], *ls[k + 1 :]]

    def duplicate(ls):
        k = _line(ls, "+SOLUTION/ESTIMATE") + 1
        dup = f" {4:5d}" + ls[k][6:]
        rest = [
            f" {int(ln[1:6]) + 1:5d}" + ln[6:] for ln in ls[k + 3 : _line(ls, "-SOLUTION/ESTIMATE")]
        ]
        return [*ls[: k + 3], dup, *rest, *ls[_line(ls, "-SOLUTION/ESTIMATE") :]]

    def partial_xyz(ls):
        k = _line(ls, "+SOLUTION/ESTIMATE") + 1
        return [
            *ls[:k],
            ls[k][:7] + "STAX  " + ls[k][13:],
            ls[k + 1][:7] + "TROTOT" + ls[k + 1][13:],
            *ls[k + 2 :],
        ]

    def bad_epoch(ls):
        k = _line(ls, "+SOLUTION/ESTIMATE") + 1
        return [*ls[:k], ls[k][:27] + "24:400:00000" + ls[k][39:], *ls[k + 1 :]]

    def indefinite(ls):
        k = _line(ls, "     2     1")
        return [*ls[:k], "     2     1  9.00000000000000E-05  1.00000000000000E-06", *ls[k + 1 :]]

    return [
        (truncated, r"file ends inside block \+SOLUTION/MATRIX_ESTIMATE"),
        (no_end, r"block \+SOLUTION/MATRIX_ESTIMATE opens inside \+SOLUTION/ESTIMATE"),
        (no_endsnx, r"no %ENDSNX line"),
        (
            index_out_of_range,
            r"line \d+, block SOLUTION/MATRIX_ESTIMATE L COVA, field 'PARA2\+0': matrix index \(12, 1\) outside 1..9",
        ),
        (wrong_triangle, r"element \(2, 3\) is not in the L triangle"),
        (non_numeric, r"line \d+, block SOLUTION/ESTIMATE, field 'VALUE': expected a number"),
        (bad_unit, r"field 'UNIT': STAX in unit 'mm'"),
        (duplicate, r"duplicate parameter STAX AAAA A 1"),
        (partial_xyz, r"site AAAA A SOLN 1 has \['STAX', 'STAZ'\] but not \['STAY'\]"),
        (bad_epoch, r"field 'REF_EPOCH': day of year or seconds out of range"),
        (indefinite, r"station 0 \('AAAA'\) is not positive semi-definite"),
    ]


@pytest.mark.parametrize(
    ("mutate", "message"), _mutations(), ids=lambda v: getattr(v, "__name__", "")
)
def test_bad_files(tmp_path: Path, mutate, message: str) -> None:
    with pytest.raises(StationFileError, match=message):
        read_stations(_write(tmp_path, "\n".join(mutate(_good())) + "\n"))


# --- removing the a-priori constraints ---------------------------------------------------


def _constrained_solution(
    tmp_path: Path, N: np.ndarray, b: np.ndarray, constrained: list[int]
) -> tuple[Path, np.ndarray]:
    """A solution of normal equations ``N, b`` (linearised at ``x_apr``) constrained at 0.1 mm."""
    x_apr = XYZ_M.ravel() + 0.01
    Q_apr = np.zeros((9, 9))
    Q_apr[constrained, constrained] = 1e-8  # (0.1 mm)^2
    P = np.zeros((9, 9))
    P[constrained, constrained] = 1e8
    Q_c = np.linalg.inv(N + P)
    x_c = x_apr + Q_c @ b
    text = sinex_text(CODES, x_c.reshape(3, 3), Q_c, apriori=(x_apr, Q_apr))
    return _write(tmp_path, text), x_apr


def test_constraints_removed_recover_the_data_alone(tmp_path: Path) -> None:
    rng = np.random.default_rng(21)
    N = np.linalg.inv(random_cov(rng, 9, scale=1e-6))  # data: about 1 mm per coordinate
    b = N @ rng.normal(scale=0.02, size=9)  # the data alone move x by about 2 cm
    path, x_apr = _constrained_solution(tmp_path, N, b, [0, 1, 2, 4])
    kept = read_stations(path)
    free = read_stations(path, constraints="remove")
    np.testing.assert_allclose(free.full_cov, np.linalg.inv(N), rtol=1e-9)
    # x_f - x_apr = N^-1 (N + P)(x_c - x_apr): the rounding of the printed x_c and x_apr
    # (half a unit of 1e-8 m in 21.14E) is amplified by |I + N^-1 P|, and no more
    amplification = np.abs(
        np.eye(9) + np.linalg.solve(N, np.diag(np.isin(range(9), [0, 1, 2, 4]) * 1e8))
    )
    bound = amplification @ np.full(9, 2 * 0.5e-8)
    error = np.abs(free.xyz.ravel() - (x_apr + np.linalg.solve(N, b)))
    assert np.all(error <= bound) and bound.max() < 1e-5
    # what was constrained was held near its a-priori value; now it is not
    assert np.all(np.sqrt(np.diag(kept.cov[0])) < 1.1e-4)
    assert np.all(np.sqrt(np.diag(free.cov[0])) > 3e-4)
    assert any("constraints on 4 parameters (AAAA, BBBB) removed" in n for n in free.notes)
    assert not any("removed" in n for n in kept.notes)


def test_constraints_removed_from_the_real_pair() -> None:
    for path, sites, n in ((BKG, "KOSG, MADR, WETT", 9), (COE, "KOSG, MADR, TROM, WTZR", 12)):
        kept, free = read_stations(path), read_stations(path, constraints="remove")
        assert free.notes[-1].startswith(f"a-priori constraints on {n} parameters ({sites})")
        kosg = kept.ids.index("KOSG")
        assert np.sqrt(np.diag(kept.cov[kosg])).max() < 1.1e-4  # held at 0.1 mm
        assert np.sqrt(np.diag(free.cov[kosg])).min() > 1e-3  # the data alone: mm
        np.linalg.cholesky(free.full_cov)
        # the whole network moves with the loosened datum: a similarity takes that up
        assert np.abs(free.xyz - kept.xyz).max() > 0.01


def test_constraints_that_cannot_be_removed(tmp_path: Path) -> None:
    rng = np.random.default_rng(22)
    A = rng.normal(size=(9, 8))
    singular = A @ A.T * 1e6  # the data leave one direction undetermined
    path, _ = _constrained_solution(tmp_path, singular, np.zeros(9), list(range(9)))
    with pytest.raises(
        StationFileError, match=r"block SOLUTION/MATRIX_APRIORI: without its .* singular"
    ):
        read_stations(path, constraints="remove")
    lines = path.read_text().splitlines()
    start = _line(lines, "+SOLUTION/MATRIX_APRIORI")
    stop = _line(lines, "-SOLUTION/MATRIX_APRIORI")
    cut = _write(tmp_path, "\n".join(lines[:start] + lines[stop + 1 :]) + "\n", "cut.snx")
    with pytest.raises(StationFileError, match=r"field 'S': 9 estimates carry constraint code"):
        read_stations(cut, constraints="remove")
    with pytest.raises(StationFileError, match=r"constraints must be one of"):
        read_stations(cut, constraints="loosen")  # type: ignore[arg-type]
