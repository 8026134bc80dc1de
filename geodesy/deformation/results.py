"""What a deformation analysis returns: the result, each station's record, and the same
figures as arrays over stations (and epochs, for a batch)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from functools import cached_property
from typing import Any

import numpy as np

from geodesy._typing import BoolArray, FloatArray
from geodesy.deformation.statistics import Ellipse, GlobalTest, horizontal_ellipses
from geodesy.exceptions import UnknownStationError
from geodesy.frames import AXES_LABELS, AxesLabels, LocalAxes
from geodesy.options import AnalysisOptions, Detection
from geodesy.similarity import SimilarityResult


@dataclass(frozen=True)
class StationRecord:
    """What the analysis says about one station.

    Displacements are ``target - (S source + t)`` of the similarity fitted to the
    stable set: the fitted residual for a station in that set, the motion
    relative to the stable network for one outside it. ENU is the local frame at
    the station's source position (GRS80).

    Attributes
    ----------
    id : str
    stable : bool
        In the stable set the final similarity is fitted to.
    moved : bool
        Detected as moved (excluded by the detection).
    displacement_ecef_m, displacement_enu_m : (3,) ndarray
        m.
    covariance_enu_m2 : (3, 3) ndarray
        Covariance of ``displacement_enu_m`` (m^2): the adjustment's residual
        covariance in the fit, the prediction covariance outside.
    sigma_enu_m : (3,) ndarray
    ellipse : Ellipse
        Horizontal error ellipse of the displacement.
    statistic, dof, p_value : float
        Per-station test (see :mod:`geodesy.deformation.statistics`).
    significant : bool
        ``p_value < alpha``.
    w_enu : (3,) ndarray
        Baarda w-tests in E, N, U.
    redundancy_enu : (3,) ndarray
        Redundancy numbers in E, N, U (NaN outside the fit).
    mdb_enu_m : (3,) ndarray
        Minimal detectable displacement in E, N, U (m).
    motion_enu_m : (3,) ndarray
        The station's motion relative to the similarity of the *other* stable stations
        (m): ``displacement_enu_m`` outside the fit; inside it the deletion residual
        ``V Q^+ e``, which the redundancy of the fit does not shrink (the fitted residual
        when fewer than 3 other stable stations remain). What monitoring reports
        (:mod:`geodesy.monitoring`).
    motion_covariance_enu_m2, motion_sigma_enu_m
        Its covariance (m^2), ``V Q^+ V`` inside the fit, and standard deviations (m).
    """

    id: str
    stable: bool
    moved: bool
    displacement_ecef_m: FloatArray
    displacement_enu_m: FloatArray
    covariance_enu_m2: FloatArray
    sigma_enu_m: FloatArray
    ellipse: Ellipse
    statistic: float
    dof: float
    p_value: float
    significant: bool
    w_enu: FloatArray
    redundancy_enu: FloatArray
    mdb_enu_m: FloatArray
    motion_enu_m: FloatArray
    motion_covariance_enu_m2: FloatArray
    motion_sigma_enu_m: FloatArray


@dataclass(frozen=True)
class DeformationResult:
    """The outcome of :func:`analyze_deformation`.

    Attributes
    ----------
    ids : tuple of str
        The stations, in the order of the input.
    stable : (n,) ndarray of bool
        In the stable set the final similarity is fitted to (the others moved).
    stable_ids, moved_ids : tuple of str
        The two sets, from ``stable``.
    similarity : SimilarityResult
        The similarity fitted to the stable set.
    global_test : GlobalTest
        Of that fit.
    stations : tuple of StationRecord
        In the order of the input; built from ``arrays`` when first read.
    arrays : StationArrays
        The same figures as (n, ...) arrays, stations in the order of the input: what a
        consumer of every station reads (the monitoring states, the JSON fields) without
        building the records.
    decided : bool
        False when the global test still fails with the minimum of stations left.
    history : tuple of str
        The decisions taken, in order.
    options : AnalysisOptions
        The options the analysis ran with (``detection``, ``alpha``, ``power``, ...).
    axes : {"enu", "xyz"}
        What the ``*_enu_m`` components of the station records are: East, North, Up
        for geocentric input, the input's own x, y, z axes otherwise
        (:func:`geodesy.frames.local_axes`).
    """

    ids: tuple[str, ...]
    stable: BoolArray
    similarity: SimilarityResult
    global_test: GlobalTest
    arrays: StationArrays
    decided: bool
    history: tuple[str, ...]
    options: AnalysisOptions
    axes: LocalAxes

    def __post_init__(self) -> None:
        self.stable.flags.writeable = False

    @cached_property
    def stable_ids(self) -> tuple[str, ...]:
        """The stations of the stable set, in the order of the input."""
        return tuple(i for i, m in zip(self.ids, self.stable.tolist(), strict=True) if m)

    @cached_property
    def moved_ids(self) -> tuple[str, ...]:
        """The stations outside it (detected as moved), in the order of the input."""
        return tuple(i for i, m in zip(self.ids, self.stable.tolist(), strict=True) if not m)

    @cached_property
    def stations(self) -> tuple[StationRecord, ...]:
        """The record of every station, in the order of the input (from :attr:`arrays`,
        when first read: most consumers of many epochs read the arrays alone)."""
        return self.arrays.records(self.ids, self.stable)

    @property
    def axes_labels(self) -> AxesLabels:
        """Names and report order of the displacement components (``axes``)."""
        return AXES_LABELS[self.axes]

    @property
    def detection(self) -> Detection:
        """The stable-point detection used."""
        return self.options.detection

    @property
    def alpha(self) -> float:
        """Significance level of every test."""
        return self.options.alpha

    @property
    def power(self) -> float:
        """Power ``1 - beta`` the MDBs refer to."""
        return self.options.power

    def station(self, station_id: str) -> StationRecord:
        """The record of one station (:class:`~geodesy.exceptions.UnknownStationError`, a
        ``KeyError``, if absent)."""
        for rec in self.stations:
            if rec.id == station_id:
                return rec
        raise UnknownStationError(station_id)


def _shape(*trailing: int, flag: bool = False) -> dict[str, Any]:
    """The metadata of a field of :class:`StationArrays`: floats with the shape
    ``trailing`` after the stations' axes, or a bool ``flag``."""
    return {"trailing": trailing, "flag": flag}


@dataclass(frozen=True)
class StationArrays:
    """The figures of :class:`StationRecord` for every station (..., n): the same names,
    shapes and units, with the stations (and epochs, for a batch) on the leading axes."""

    # each with its shape after the stations' axes (for empty())
    displacement_ecef_m: FloatArray = field(metadata=_shape(3))
    displacement_enu_m: FloatArray = field(metadata=_shape(3))
    covariance_enu_m2: FloatArray = field(metadata=_shape(3, 3))
    sigma_enu_m: FloatArray = field(metadata=_shape(3))
    statistic: FloatArray = field(metadata=_shape())
    dof: FloatArray = field(metadata=_shape())
    p_value: FloatArray = field(metadata=_shape())
    significant: BoolArray = field(metadata=_shape(flag=True))
    w_enu: FloatArray = field(metadata=_shape(3))
    redundancy_enu: FloatArray = field(metadata=_shape(3))
    mdb_enu_m: FloatArray = field(metadata=_shape(3))
    motion_enu_m: FloatArray = field(metadata=_shape(3))
    motion_covariance_enu_m2: FloatArray = field(metadata=_shape(3, 3))
    motion_sigma_enu_m: FloatArray = field(metadata=_shape(3))

    @classmethod
    def empty(cls, *shape: int) -> StationArrays:
        """NaN figures (and no significance) for stations on the leading axes ``shape``
        (e.g. epochs, stations), to fill in."""
        return cls(
            **{
                f.name: np.zeros(shape, dtype=bool)
                if f.metadata["flag"]
                else np.full((*shape, *f.metadata["trailing"]), np.nan)
                for f in fields(cls)
            }
        )

    def __getitem__(self, index: Any) -> StationArrays:
        """The arrays at ``index`` of their leading axis (an epoch of a batch, or a
        selection of epochs or stations)."""
        return StationArrays(**{f: getattr(self, f)[index] for f in STATION_FIELDS})

    def records(self, ids: Sequence[str], stable: BoolArray) -> tuple[StationRecord, ...]:
        """The records of the stations ``ids`` (n,), whose arrays these are."""
        ellipses = horizontal_ellipses(self.covariance_enu_m2)
        # the scalars as Python floats, once for all stations; the loop only hands out rows
        scalars = ("statistic", "dof", "p_value", "significant")
        columns = {
            f: getattr(self, f).tolist() if f in scalars else getattr(self, f)
            for f in STATION_FIELDS
        }
        return tuple(
            StationRecord(
                id=sid,
                stable=bool(stable[a]),
                moved=not stable[a],
                ellipse=ellipses[a],
                **{f: v[a] for f, v in columns.items()},
            )
            for a, sid in enumerate(ids)
        )


STATION_FIELDS = tuple(f.name for f in fields(StationArrays))
"""The names of :class:`StationArrays`' arrays (those of :class:`StationRecord`'s figures)."""
