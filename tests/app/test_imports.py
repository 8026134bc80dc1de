"""Importing the service or the report builds nothing: no files, no threads, no backend."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PROBE = """
import sys, threading
import app.main, geodesy.cli, geodesy.report.document
from geodesy.report import figures
figures.vertical  # the module is usable without pyplot
print(threading.active_count(), "matplotlib.pyplot" in sys.modules)
"""


def test_importing_the_app_creates_no_file_and_no_thread(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if not k.startswith("GEODESY_")}
    proc = subprocess.run(
        [sys.executable, "-c", PROBE],
        cwd=tmp_path,
        env={**env, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # no var/, no database
    threads, pyplot = proc.stdout.split()
    assert threads == "1"  # no job pool
    assert pyplot == "False"  # the global matplotlib backend is left alone


def test_a_figure_does_not_touch_pyplot(tmp_path: Path) -> None:
    probe = (
        "import sys\n"
        "from geodesy.report import figures\n"
        "from geodesy import read_stations, pair_epochs\n"
        "from geodesy.samples import sample_path\n"
        "with sample_path('istanbul_1997-10.csv') as a, sample_path('istanbul_1998-03.csv') as b:\n"
        "    p = pair_epochs(read_stations(a), read_stations(b))\n"
        "png = figures.vertical(p.analyze())\n"
        "print(png[:4] == b'\\x89PNG', 'matplotlib.pyplot' in sys.modules)\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", probe],
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["True", "False"]
