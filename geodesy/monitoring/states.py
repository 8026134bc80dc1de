"""The state of a station at one epoch against warning and alarm levels, and its velocity.

A monitoring network compares each new epoch with its reference (one epoch, or each
station's expected position, :mod:`geodesy.monitoring.reference`) by
:func:`geodesy.analyze_deformation`; this module turns the station records of such an
analysis into the raw states of that epoch (:mod:`geodesy.monitoring.persistence`
holds them over epochs), and a station's displacement series into a velocity.

State rules (on each station's motion relative to the similarity of the other stable
stations, :attr:`geodesy.deformation.StationRecord.motion_enu_m`, in the reporting axes
of the analysis: East/North/Up, or the input's x/y/z; "horizontal" is the length of the
first two components, "vertical" the absolute third; significance is the station test
of the analysis):

* ``"ok"``: the station test is not significant at ``alpha``;
* ``"moved"``: significant, below both warning levels;
* ``"warning"``: significant, at or over a warning level (horizontal or vertical);
* ``"alarm"``: significant, at or over an alarm level;
* ``"no_data"``: the station is not in the epoch (set by the caller);
* ``"training"``: the epoch is in (or before) the training window of the reference
  model: shown, never alerted;
* ``"no_model"``: the reference model has no expected position for the station (too
  little data in the training window).

The first four are *levels* (ordered, :data:`LEVELS`); the others are not.

A displacement over a level that the test does not find significant stays ``"ok"``:
the levels classify motions the data can tell from noise.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, cast, get_args

import numpy as np
from numpy.typing import ArrayLike

from geodesy._typing import FloatArray
from geodesy.deformation import DeformationResult
from geodesy.exceptions import InputShapeError, OptionError

State = Literal["ok", "moved", "warning", "alarm", "no_data", "training", "no_model"]
STATES: tuple[State, ...] = get_args(State)
LEVELS: tuple[State, ...] = ("ok", "moved", "warning", "alarm")
"""The states that are levels, in increasing severity."""
MIN_TREND_EPOCHS = 3
"""Fewest epochs a velocity is estimated from."""


@dataclass(frozen=True)
class Thresholds:
    """Warning and alarm levels of a displacement (mm), horizontal and vertical.

    Examples
    --------
    >>> Thresholds(10.0, 20.0, 15.0, 30.0).horizontal_alarm_mm
    20.0
    """

    horizontal_warning_mm: float
    horizontal_alarm_mm: float
    vertical_warning_mm: float
    vertical_alarm_mm: float

    def __post_init__(self) -> None:
        for kind in ("horizontal", "vertical"):
            warning = getattr(self, f"{kind}_warning_mm")
            alarm = getattr(self, f"{kind}_alarm_mm")
            if not (np.isfinite(warning) and np.isfinite(alarm) and 0 < warning <= alarm):
                raise OptionError(
                    f"Thresholds: {kind} levels need 0 < warning <= alarm (mm), got "
                    f"warning {warning!r}, alarm {alarm!r}."
                )

    def classify(self, displacement_mm: ArrayLike, significant: ArrayLike) -> tuple[State, ...]:
        """States of stations from their displacements (n, 3) mm and test results (n,) bool."""
        d = np.atleast_2d(np.asarray(displacement_mm, dtype=float))
        sig = np.atleast_1d(np.asarray(significant, dtype=bool))
        if d.shape != (sig.shape[0], 3):
            raise InputShapeError(
                f"Thresholds.classify: expected displacements ({sig.shape[0]}, 3), got {d.shape}."
            )
        horizontal, vertical = np.hypot(d[:, 0], d[:, 1]), np.abs(d[:, 2])
        alarm = (horizontal >= self.horizontal_alarm_mm) | (vertical >= self.vertical_alarm_mm)
        warning = (horizontal >= self.horizontal_warning_mm) | (
            vertical >= self.vertical_warning_mm
        )
        level = np.where(alarm, "alarm", np.where(warning, "warning", "moved"))
        return tuple(cast(State, str(s)) if k else "ok" for s, k in zip(level, sig, strict=True))


DEFAULT_THRESHOLDS = Thresholds(
    horizontal_warning_mm=10.0,
    horizontal_alarm_mm=20.0,
    vertical_warning_mm=30.0,
    vertical_alarm_mm=60.0,
)
"""The levels of a network created without any (``geodesy monitor init``, ``POST
/v1/networks``): 10 / 20 mm horizontal, 30 / 60 mm vertical (GNSS heights are about
three times noisier than positions)."""


@dataclass(frozen=True)
class StationState:
    """What a dashboard shows of one station at one epoch.

    Attributes
    ----------
    id : str
    state : {"ok", "moved", "warning", "alarm"}
    displacement_mm, sigma_mm : (3,) ndarray
        Motion since the reference epoch relative to the other stable stations, and its
        standard deviations (mm), in the analysis's reporting axes.
    p_value : float
        Of the station test.
    """

    id: str
    state: State
    displacement_mm: FloatArray
    sigma_mm: FloatArray
    p_value: float


def station_states(result: DeformationResult, thresholds: Thresholds) -> tuple[StationState, ...]:
    """The state of every station of an analysis (epoch against the reference epoch)."""
    arrays = result.arrays
    d_mm = 1e3 * arrays.motion_enu_m.reshape(-1, 3)
    s_mm = 1e3 * arrays.motion_sigma_enu_m.reshape(-1, 3)
    states = thresholds.classify(d_mm, arrays.significant.tolist())
    p_values = arrays.p_value.tolist()
    return tuple(
        StationState(sid, state, d_mm[k], s_mm[k], p_values[k])
        for k, (sid, state) in enumerate(zip(result.ids, states, strict=True))
    )


@dataclass(frozen=True)
class StationSeries:
    """One station's displacements from the reference epoch, in epoch order.

    Attributes
    ----------
    station : str
    epochs_yr : (m,) ndarray
        Decimal years, increasing.
    displacement_mm, sigma_mm : (m, 3) ndarray
        As :attr:`StationState.displacement_mm` and ``sigma_mm``, per epoch (mm).
    states : (m,) tuple of str
        The state at each epoch.
    """

    station: str
    epochs_yr: FloatArray
    displacement_mm: FloatArray
    sigma_mm: FloatArray
    states: tuple[State, ...]

    def __post_init__(self) -> None:
        m = self.epochs_yr.shape[0]
        if (
            self.epochs_yr.shape != (m,)
            or self.displacement_mm.shape != (m, 3)
            or self.sigma_mm.shape != (m, 3)
            or len(self.states) != m
        ):
            raise InputShapeError(
                f"StationSeries {self.station!r}: expected epochs (m,), displacements and "
                f"sigmas (m, 3) and m states, got {self.epochs_yr.shape}, "
                f"{self.displacement_mm.shape}, {self.sigma_mm.shape}, {len(self.states)}."
            )


@dataclass(frozen=True)
class Trend:
    """A linear trend of a displacement series, per component.

    Attributes
    ----------
    velocity_mm_per_yr, sigma_mm_per_yr : (3,) ndarray
        Slope and its standard deviation (mm/yr). The formal sigma from the given
        sigmas is scaled by ``sqrt(chi2 / dof)`` when the scatter is larger than they
        say (never scaled down).
    epochs : int
        Epochs used.
    span_yr : float
        First to last epoch (yr).
    """

    velocity_mm_per_yr: FloatArray
    sigma_mm_per_yr: FloatArray
    epochs: int
    span_yr: float


def linear_trend(epochs_yr: ArrayLike, values_mm: ArrayLike, sigmas_mm: ArrayLike) -> Trend:
    """Weighted least-squares straight line through each component of a series.

    Parameters
    ----------
    epochs_yr : (m,) array_like
        Decimal years.
    values_mm, sigmas_mm : (m, 3) array_like
        Displacements and their standard deviations (mm), independent epochs assumed.

    Raises
    ------
    InputShapeError
        Fewer than :data:`MIN_TREND_EPOCHS` epochs, a zero span, or shapes that differ.

    Examples
    --------
    >>> t = np.array([2020.0, 2020.5, 2021.0])
    >>> tr = linear_trend(t, np.outer(t - 2020.0, [2.0, -1.0, 0.0]), np.ones((3, 3)))
    >>> tr.velocity_mm_per_yr.round(12) + 0.0
    array([ 2., -1.,  0.])
    """
    t = np.asarray(epochs_yr, dtype=float)
    y = np.asarray(values_mm, dtype=float)
    s = np.asarray(sigmas_mm, dtype=float)
    if y.shape != (t.shape[0], 3) or s.shape != y.shape:
        raise InputShapeError(
            f"linear_trend: expected values and sigmas ({t.shape[0]}, 3), got {y.shape}, {s.shape}."
        )
    if t.shape[0] < MIN_TREND_EPOCHS or not np.ptp(t) > 0:
        raise InputShapeError(
            f"linear_trend: need {MIN_TREND_EPOCHS} epochs over a non-zero span, got {t.shape[0]}."
        )
    if not (np.isfinite(t).all() and np.isfinite(y).all() and (s > 0).all()):
        raise InputShapeError("linear_trend: epochs, values and sigmas must be finite, sigmas > 0.")
    dt = (t - t.mean())[:, None]  # centred: intercept and slope nearly uncorrelated
    w = 1.0 / s**2  # (m, 3)
    return trend_from_sums(
        t.shape[0] * np.ones(3),
        w.sum(axis=0),
        (w * dt).sum(axis=0),
        (w * dt**2).sum(axis=0),
        (w * y).sum(axis=0),
        (w * y * dt).sum(axis=0),
        (w * y**2).sum(axis=0),
        float(np.ptp(t)),
    )


def trend_from_sums(
    count: ArrayLike,
    sw: ArrayLike,
    swt: ArrayLike,
    swtt: ArrayLike,
    swy: ArrayLike,
    swyt: ArrayLike,
    swyy: ArrayLike,
    span_yr: float,
) -> Trend:
    """:func:`linear_trend` from the weighted sums of a series (so a database can add them up).

    Each argument is (3,), one value per component: the number of epochs, and the sums
    of ``w``, ``w t``, ``w t^2``, ``w y``, ``w y t``, ``w y^2`` with ``w = 1 / sigma^2``
    (mm^-2), ``y`` in mm and ``t`` in years from an origin near the data (the
    reference epoch, say: far from it the sums lose digits).
    """
    n = np.asarray(count, dtype=float)
    n00, n01, n11 = (np.asarray(v, dtype=float) for v in (sw, swt, swtt))
    b0, b1, yy = (np.asarray(v, dtype=float) for v in (swy, swyt, swyy))
    det = n00 * n11 - n01**2
    slope = (n00 * b1 - n01 * b0) / det
    intercept = (n11 * b0 - n01 * b1) / det
    chi2 = np.maximum(yy - intercept * b0 - slope * b1, 0.0)  # sum of w r^2 at the optimum
    dof = n - 2
    factor = np.where(dof > 0, np.maximum(1.0, chi2 / np.maximum(dof, 1)), 1.0)
    sigma = np.sqrt(factor * n00 / det)
    return Trend(slope, sigma, int(n.max()), float(span_yr))
