"""SINEX 0.05, 1.x and 2.x solutions: station coordinates, velocities, full covariance.

:mod:`.layout` (columns, blocks, epochs), :mod:`.read` (:func:`read_sinex`),
:mod:`.matrix` (the matrix blocks), :mod:`.stations` (:func:`sinex_stations`: the stations
at an epoch) and :mod:`.write` (:func:`write_sinex`).
"""

from geodesy.io.sinex.layout import format_sinex_epoch, parse_sinex_epoch
from geodesy.io.sinex.matrix import covariance_of_correlations
from geodesy.io.sinex.read import STD_DEV_RTOL, Estimate, SinexSolution, read_sinex
from geodesy.io.sinex.stations import sinex_stations
from geodesy.io.sinex.write import write_sinex

__all__ = [
    "STD_DEV_RTOL",
    "Estimate",
    "SinexSolution",
    "covariance_of_correlations",
    "format_sinex_epoch",
    "parse_sinex_epoch",
    "read_sinex",
    "sinex_stations",
    "write_sinex",
]
