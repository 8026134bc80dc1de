"""The report of a monitoring network: station states, each station's series, the
parameter series and the alerts, as one self-contained HTML page.

The caller (the ``geodesy monitor report`` command, the service) reads the network's
store and fills a :class:`MonitoringReport`; this module only draws and writes it.
"""

from __future__ import annotations

import html
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from geodesy._typing import FloatArray
from geodesy.frames import AxesLabels
from geodesy.monitoring import State, StationSeries, Thresholds
from geodesy.report import figures, page
from geodesy.report.figures import StationTrack


@dataclass(frozen=True)
class StationStatus:
    """A station's latest state; the vectors (3,) in mm or mm/yr, None without data."""

    id: str
    state: State
    epoch_yr: float | None
    displacement_mm: FloatArray | None
    sigma_mm: FloatArray | None
    p_value: float | None
    velocity_mm_per_yr: FloatArray | None
    velocity_sigma_mm_per_yr: FloatArray | None


@dataclass(frozen=True)
class AlertRecord:
    """A state change of a station at an epoch."""

    station: str
    epoch_yr: float
    previous_state: State
    state: State
    displacement_mm: FloatArray


@dataclass(frozen=True)
class MonitoringReport:
    """Everything the report of a network shows.

    Attributes
    ----------
    parameter_epochs_yr : (m,) ndarray
    parameters, parameter_sigmas : (m, 7) ndarray
        The similarity of every epoch against the reference (units of
        :data:`geodesy.similarity.PARAMETER_NAMES`), and its sigmas.
    """

    name: str
    axes: AxesLabels
    thresholds: Thresholds
    reference_epoch_yr: float | None
    latest_epoch_yr: float | None
    stations: Sequence[StationStatus]
    series: Sequence[StationSeries]
    parameter_epochs_yr: FloatArray
    parameters: FloatArray
    parameter_sigmas: FloatArray
    alerts: Sequence[AlertRecord]
    reference: str = ""
    """What the epochs are analysed against, in words (empty: one reference epoch)."""
    tracks: Mapping[str, StationTrack] = field(default_factory=dict)
    """Per station, its position and where the reference expects it (the figures draw
    the deviations alone for a station without one)."""
    training_yr: tuple[float, float] | None = None
    """The training window of a fitted model (decimal years)."""


def _vector(v: FloatArray | None, digits: int = 1) -> str:
    return "" if v is None else ", ".join(f"{x:.{digits}f}" for x in v)


def _epoch(t: float | None) -> str:
    return "" if t is None else f"{t:.4f}"


def render_monitoring_html(r: MonitoringReport) -> str:
    """One self-contained HTML page (figures as PNG data URIs, the check script of
    :mod:`geodesy.report.page`)."""
    comps = "/".join(r.axes.components)
    th = r.thresholds
    levels = (
        f"Levels: {r.axes.horizontal} warning {th.horizontal_warning_mm:g} mm, alarm "
        f"{th.horizontal_alarm_mm:g} mm; vertical warning {th.vertical_warning_mm:g} mm, alarm "
        f"{th.vertical_alarm_mm:g} mm."
    )
    status_rows = [
        [
            s.id,
            s.state,
            _epoch(s.epoch_yr),
            _vector(s.displacement_mm),
            _vector(s.sigma_mm),
            "" if s.p_value is None else f"{s.p_value:.3g}",
            _vector(s.velocity_mm_per_yr),
            _vector(s.velocity_sigma_mm_per_yr),
        ]
        for s in r.stations
    ]
    reference = r.reference or f"the epoch {_epoch(r.reference_epoch_yr)}"
    parts = [
        f"<p>Reference: {html.escape(reference)}; latest epoch {_epoch(r.latest_epoch_yr)} "
        f"(decimal years). Displacements are each station's motion from its reference "
        f"relative to the similarity of the other stable stations, in "
        f"{html.escape(r.axes.described())}. {html.escape(levels)}</p>",
        "<h2>Stations</h2>",
        page.table(
            [
                "station",
                "state",
                "epoch",
                f"{comps} [mm]",
                f"sigma {comps} [mm]",
                "p",
                f"velocity {comps} [mm/yr]",
                "sigma [mm/yr]",
            ],
            status_rows,
        ),
        "<h2>Time series</h2>",
    ]
    for series in r.series:
        if series.epochs_yr.size:
            figure = figures.station_series(
                series,
                r.thresholds,
                r.axes,
                track=r.tracks.get(series.station),
                training_yr=r.training_yr,
            )
            parts.append(page.img(figure, series.station))
    if r.parameter_epochs_yr.size:
        parts += [
            "<h2>Parameters</h2>",
            page.img(
                figures.time_series(r.parameter_epochs_yr, r.parameters, r.parameter_sigmas),
                "transformation parameters per epoch",
            ),
        ]
    parts += [
        "<h2>Alerts</h2>",
        page.table(
            ["station", "epoch", "from", "to", f"{comps} [mm]"],
            [
                [
                    a.station,
                    _epoch(a.epoch_yr),
                    a.previous_state,
                    a.state,
                    _vector(a.displacement_mm),
                ]
                for a in r.alerts
            ],
        )
        if r.alerts
        else "<p>No state changes.</p>",
    ]
    return page.document(f"Monitoring network {r.name}", parts)


__all__ = [
    "AlertRecord",
    "MonitoringReport",
    "StationStatus",
    "StationTrack",
    "render_monitoring_html",
]
