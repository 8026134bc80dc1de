"""Station position time series: reading every common format, trajectory models, velocities.

Library only (the service and the CLI call it): :func:`read_series` gives a
:class:`TimeSeries` of ENU displacements with covariances; :mod:`.midas` the robust
MIDAS velocity; :mod:`.model` the trajectory model and its results, :mod:`.trajectory` its
fit with the noise model (:mod:`.noise` the fast likelihood, :mod:`.maximise` its search,
:mod:`.outliers` the screening before it, :mod:`.prediction` where the station is expected);
:mod:`.steps` step lists and :mod:`.stepsearch` the search for undocumented steps;
:mod:`.velocities` files to trajectories and velocities, many at once.
"""

from geodesy.timeseries.midas import MidasVelocity, midas_velocity
from geodesy.timeseries.model import (
    NOISE_MODELS,
    SEASONAL_PERIODS_YR,
    TRAJECTORY_NOISE,
    ComponentFit,
    NoiseEstimate,
    NoiseModel,
    Postseismic,
    Trajectory,
)
from geodesy.timeseries.outliers import screen_outliers
from geodesy.timeseries.readers import SERIES_FORMATS, detect_series_format, read_series
from geodesy.timeseries.series import ENU, TimeSeries, enu_from_ecef, write_series
from geodesy.timeseries.steps import StepEntry, read_steps, station_steps
from geodesy.timeseries.stepsearch import FoundStep, StepSearch, find_steps
from geodesy.timeseries.trajectory import fit_trajectory

__all__ = [
    "ENU",
    "NOISE_MODELS",
    "SEASONAL_PERIODS_YR",
    "SERIES_FORMATS",
    "TRAJECTORY_NOISE",
    "ComponentFit",
    "FoundStep",
    "MidasVelocity",
    "NoiseEstimate",
    "NoiseModel",
    "Postseismic",
    "StepEntry",
    "StepSearch",
    "TimeSeries",
    "Trajectory",
    "detect_series_format",
    "enu_from_ecef",
    "find_steps",
    "fit_trajectory",
    "midas_velocity",
    "read_series",
    "read_steps",
    "screen_outliers",
    "station_steps",
    "write_series",
]
