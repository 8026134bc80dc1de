"""Series files to trajectories and velocities: one station, or many on a Dask cluster.

:class:`SeriesOptions` are the options of ``geodesy series`` (format, noise model,
seasonal periods, steps as epochs or a step list, outlier screening, step search);
:func:`fit_file` reads and fits one file with them, :func:`station_velocities` gives
the velocity rows of many files (the trajectory's and MIDAS's per station), in chunks
of :data:`CHUNK_FILES` here or as the tasks of a ``dask.distributed`` scheduler
(:func:`geodesy.parallel.map_chunks`): the rows are the same either way.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from geodesy._typing import FloatArray
from geodesy.epochs import EpochLike, parse_epoch
from geodesy.exceptions import GeodesyError
from geodesy.parallel import map_chunks
from geodesy.timeseries.midas import midas_velocity
from geodesy.timeseries.model import SEASONAL_PERIODS_YR, TRAJECTORY_NOISE, NoiseModel, Trajectory
from geodesy.timeseries.outliers import screen_outliers
from geodesy.timeseries.readers import read_series
from geodesy.timeseries.series import TimeSeries
from geodesy.timeseries.steps import read_steps, station_steps
from geodesy.timeseries.stepsearch import StepSearch, find_steps
from geodesy.timeseries.trajectory import fit_trajectory

CHUNK_FILES = 1
"""Series per chunk (per Dask task). A power-law fit takes seconds a station (a 20-year
series about ten), against milliseconds of a task's overhead: one file a task keeps the
workers balanced and the progress moving."""


@dataclass(frozen=True)
class SeriesOptions:
    """How a station's series file becomes its trajectory.

    ``steps`` are epochs (ISO dates or decimal years), every one fitted (one outside the
    series is an error); ``step_list`` is the path of a step list in NGL's layout
    (:func:`~geodesy.timeseries.read_steps`), from which each station takes its own
    steps, those outside its series dropped with a note.
    """

    format: str | None = None
    noise: NoiseModel = TRAJECTORY_NOISE
    periods_yr: tuple[float, ...] = SEASONAL_PERIODS_YR
    steps: tuple[str, ...] = ()
    step_list: str | None = None
    reference_epoch: str | None = None
    screen_outliers: bool = False
    find_steps: bool = False

    def steps_of(self, series: TimeSeries) -> tuple[list[EpochLike], TimeSeries]:
        """The steps of ``series`` and the series with a note of the steps of the list
        that lie outside it."""
        steps: list[EpochLike] = list(self.steps)
        if self.step_list is None:
            return steps, series
        dates = station_steps(read_steps(self.step_list), series.station)
        first, last = float(series.epochs[0]), float(series.epochs[-1])
        inside = [d for d in dates if first < parse_epoch(d) <= last]
        if len(inside) < len(dates):
            note = (
                f"{series.station}: {len(dates) - len(inside)} of its {len(dates)} steps in "
                f"{self.step_list} lie outside the series ({first:.4f}-{last:.4f}) and are "
                "not fitted."
            )
            series = dataclasses.replace(series, notes=(*series.notes, note))
        return [*steps, *inside], series


def fit_file(
    path: str | Path, options: SeriesOptions
) -> tuple[TimeSeries, Trajectory, StepSearch | None]:
    """Read and fit one series file: the series as fitted (screened, with its notes),
    its trajectory, and the step search when ``options.find_steps``."""
    series = read_series(path, options.format)
    steps, series = options.steps_of(series)
    if options.screen_outliers:
        series = screen_outliers(series, periods_yr=options.periods_yr, steps=steps)
    # the trajectory's terms, the same for a fit and for a step search
    terms: dict[str, Any] = {
        "noise": options.noise,
        "periods_yr": options.periods_yr,
        "steps": steps,
        "reference_epoch": options.reference_epoch,
    }
    if options.find_steps:
        search = find_steps(series, **terms)
        return series, search.trajectory, search
    return series, fit_trajectory(series, **terms), None


@dataclass(frozen=True)
class VelocityRow:
    """One station's velocity by one method (the noise model's or ``"midas"``), or why
    the file gave none (``error``, the other fields empty)."""

    path: str
    station: str = ""
    method: str = ""
    first_epoch: float = float("nan")
    last_epoch: float = float("nan")
    records: int = 0
    velocity_mm_per_yr: FloatArray = dataclasses.field(default_factory=lambda: np.full(3, np.nan))
    sigma_mm_per_yr: FloatArray = dataclasses.field(default_factory=lambda: np.full(3, np.nan))
    interval95_mm_per_yr: FloatArray = dataclasses.field(default_factory=lambda: np.full(3, np.nan))
    """Half-widths of the 95 % intervals (1.96 sigma for MIDAS)."""
    error: str | None = None


def velocity_chunk(paths: Sequence[str], options: SeriesOptions) -> list[VelocityRow]:
    """The velocity rows of the files ``paths`` (one task of :func:`station_velocities`)."""
    rows = []
    for path in paths:
        try:
            s, fit, _ = fit_file(path, options)
            m = midas_velocity(s, steps=fit.steps)
        except (GeodesyError, OSError) as err:
            rows.append(VelocityRow(str(path), error=str(err)))
            continue
        for method, v, sd, half in (
            (
                options.noise,
                fit.velocity_mm_per_yr,
                fit.velocity_sigma_mm_per_yr,
                fit.velocity_interval95_mm_per_yr,
            ),
            (
                "midas",
                m.velocity_mm_per_yr,
                m.velocity_sigma_mm_per_yr,
                1.96 * m.velocity_sigma_mm_per_yr,
            ),
        ):
            rows.append(
                VelocityRow(
                    str(path),
                    station=s.station,
                    method=method,
                    first_epoch=float(s.epochs[0]),
                    last_epoch=float(s.epochs[-1]),
                    records=len(s),
                    velocity_mm_per_yr=v,
                    sigma_mm_per_yr=sd,
                    interval95_mm_per_yr=half,
                )
            )
    return rows


def station_velocities(
    paths: Sequence[str],
    options: SeriesOptions,
    *,
    scheduler: str | None = None,
    progress: Callable[[int], object] | None = None,
) -> list[VelocityRow]:
    """The velocity rows of every file of ``paths``, in their order: per station its
    trajectory's velocity and MIDAS's, or one error row. ``scheduler`` and ``progress``
    as :func:`geodesy.parallel.map_chunks` (the files must be readable by the workers)."""
    chunks = [list(paths[k : k + CHUNK_FILES]) for k in range(0, len(paths), CHUNK_FILES)]
    return map_chunks(velocity_chunk, chunks, (options,), scheduler=scheduler, progress=progress)
