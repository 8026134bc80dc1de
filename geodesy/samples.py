"""The sample data shipped inside the package.

The files are those of ``data/`` in a checkout (``geodesy/_data`` is a link to it,
which the wheel build turns into copies; ``data/README.md`` gives their sources),
so ``geodesy demo`` and the service's ``GEODESY_LOAD_SAMPLES`` work from an
installed package in any directory.

Examples
--------
>>> from geodesy.io import read_stations
>>> with sample_path("istanbul_1997-10.csv") as path:
...     len(read_stations(path))
5
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from importlib.resources import as_file, files
from importlib.resources.abc import Traversable
from pathlib import Path

SAMPLE_DATASETS = (
    "istanbul_1997-10.csv",
    "istanbul_1998-03.csv",
    "sinex/istanbul_1997-10.snx",
    "sinex/istanbul_1998-03.snx",
    "sinex/auspos_str1_excerpt.snx",
)
"""The samples the service loads as datasets (``GEODESY_LOAD_SAMPLES=1``), by relative path."""


def sample(name: str) -> Traversable:
    """The packaged sample ``name`` (a path relative to ``data/``, e.g. ``"sinex/x.snx"``).

    Raises
    ------
    FileNotFoundError
        No such sample.
    """
    resource = files("geodesy").joinpath("_data", *name.split("/"))
    if not resource.is_file():
        raise FileNotFoundError(f"no sample {name!r} in the geodesy package")
    return resource


def sample_path(name: str) -> AbstractContextManager[Path]:
    """A context manager giving a file-system path of the sample ``name``."""
    return as_file(sample(name))
