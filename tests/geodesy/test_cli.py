"""The ``geodesy`` command line: output and exit codes."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from geodesy.cli import main

DATA = Path(__file__).resolve().parents[2] / "data"
E1, E2 = str(DATA / "istanbul_1997-10.csv"), str(DATA / "istanbul_1998-03.csv")


def test_estimate_report(capsys) -> None:
    assert main(["estimate", E1, E2]) == 0
    out = capsys.readouterr().out
    assert "-274.670835" in out and "0.002887644 deg" in out
    assert "IST2" in out and "+proj=helmert" in out


def test_console_script_runs() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "geodesy.cli", "estimate", E1, E2, "--method", "gauss_newton"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert "method gauss_newton" in proc.stdout


def test_invalid_file_exit_3(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("station,x_m\nA,1\n")
    assert main(["estimate", str(bad), E2]) == 3
    assert "bad.csv, line 1: missing column" in capsys.readouterr().err


def test_too_few_common_stations_exit_3(tmp_path: Path, capsys) -> None:
    lines = Path(E2).read_text().splitlines()
    few = tmp_path / "few.csv"
    few.write_text("\n".join(lines[:3]) + "\n")
    assert main(["estimate", E1, str(few)]) == 3
    assert "only 2 stations in common" in capsys.readouterr().err


def test_convergence_failure_exit_4(capsys) -> None:
    assert main(["estimate", E1, E2, "--tol", "0", "--max-iter", "1", "--initial", "identity"]) == 4
    assert "did not converge in 1 iterations" in capsys.readouterr().err


def test_usage_error_exit_2() -> None:
    with pytest.raises(SystemExit) as info:
        main(["estimate", E1])
    assert info.value.code == 2


def test_estimate_from_sinex_files(capsys) -> None:
    snx = DATA / "sinex"
    assert (
        main(["estimate", str(snx / "istanbul_1997-10.snx"), str(snx / "istanbul_1998-03.snx")])
        == 0
    )
    assert "-274.670835" in capsys.readouterr().out


def test_time_series_without_epoch_exit_3(capsys) -> None:
    ts = str(DATA / "ngl" / "AREQ.IGS08.txyz2")
    assert main(["estimate", ts, ts]) == 3
    assert "needs an epoch" in capsys.readouterr().err


def test_analyze_report_undecidable_exit_4(capsys) -> None:
    """Istanbul cannot be decided at its covariances: the report is printed, exit code 4."""
    assert main(["analyze", E1, E2]) == 4
    captured = capsys.readouterr()
    assert "undecidable" in captured.err
    out = captured.out
    assert "GLOBAL TEST" in out and "RESIDUALS IN LOCAL SYSTEM (NORTH, EAST, UP)" in out
    assert "UNDECIDABLE" in out and "HISTORY" in out


def test_messages_say_flags_file_names_and_counts(tmp_path: Path, capsys) -> None:
    """A hint names the flag (it said `pass format=`), a missing file its name and reason
    (not `[Errno 2]`), and one station is not "1 stations"."""
    odd = tmp_path / "notes.txt"
    odd.write_text("nothing a reader knows\n")
    assert main(["estimate", str(odd), E2]) == 3
    err = capsys.readouterr().err
    assert "format is not recognised" in err and "(--format)" in err and "format=" not in err
    assert main(["estimate", str(tmp_path / "nope.csv"), E2]) == 3
    err = capsys.readouterr().err
    assert "nope.csv: cannot be read (No such file or directory)" in err and "Errno" not in err
    lines = Path(E2).read_text().splitlines()
    one = tmp_path / "one.csv"
    one.write_text("\n".join(lines[:2]) + "\n")
    assert main(["estimate", E1, str(one)]) == 3
    assert "only 1 station in common" in capsys.readouterr().err
