"""Reading a network: status, series, parameters, alerts, report."""

from __future__ import annotations

import csv
import io
from typing import cast

import numpy as np
from sqlalchemy import select

from app.db import Alert, NetworkEpoch, StationEpoch, StationSummary
from app.schemas import (
    AlertOut,
    ExpectedSeriesOut,
    ParametersOut,
    ParametersPoint,
    SeriesOut,
    SeriesPoint,
    StationStatusOut,
    StatusOut,
)
from app.services.errors import NotFoundError
from app.services.networks.base import NetworkBase
from app.services.networks.rows import (
    _displacement_mm,
    _latest_rows,
    _reference_out,
    _sigma_mm,
    _thresholds,
    _vector,
    alert_out,
    epoch_key,
)
from geodesy.frames import AXES_LABELS, LocalAxes, plan_coordinates
from geodesy.monitoring import (
    MIN_TREND_EPOCHS,
    ExpectedPositions,
    ReferenceModel,
    SolutionReference,
    State,
    StationSeries,
    TrajectoryReference,
    VelocityTable,
    expected_track,
    trend_from_sums,
)
from geodesy.report.monitoring import AlertRecord, MonitoringReport, StationStatus, StationTrack
from geodesy.similarity import PARAMETER_NAMES
from geodesy.stations import StationSet

MAX_TRACK_EPOCHS = 400
"""Most epochs a series' expected track is given at (it is smooth: a year is 60 of them,
and the positions are interpolated on it)."""


def _place(
    stations: list[StationStatusOut],
    where: StationSet | ExpectedPositions | None,
    epoch: float | None,
) -> None:
    """Each station's expected position at ``epoch`` on the plan (lon/lat, metres)."""
    if where is None or epoch is None:
        return
    sset = where if isinstance(where, StationSet) else where.at([epoch])[0]
    plan, lon_lat = plan_coordinates(sset.xyz)
    index = {sid: k for k, sid in enumerate(sset.ids)}
    for st in stations:
        k = index.get(st.id)
        if k is not None:
            st.plan_m = plan[k].tolist()
            if lon_lat is not None:
                st.lon_deg, st.lat_deg = float(lon_lat[k, 0]), float(lon_lat[k, 1])


def series_csv(series: SeriesOut) -> str:
    """A station's series as CSV: epoch, displacement and sigma (mm), state."""
    names = ("e", "n", "u") if series.axes != "xyz" else ("x", "y", "z")
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(
        ["epoch_year", *(f"d{c}_mm" for c in names), *(f"sigma_{c}_mm" for c in names), "state"]
    )
    for p in series.points:
        w.writerow([p.epoch, *p.displacement_enu_mm, *p.sigma_enu_mm, p.state])
    return buf.getvalue()


class Queries(NetworkBase):
    """Reads: a network's status, a station's series, the parameters, alerts and report."""

    def status(self, network_id: str) -> StatusOut:
        """The latest state of every station, and its velocity (from the summaries: no series)."""
        with self.db.session() as s:
            net = self._row(s, network_id)
            latest = s.scalars(
                select(NetworkEpoch)
                .where(NetworkEpoch.network_id == net.id, NetworkEpoch.parameters.is_not(None))
                .order_by(NetworkEpoch.epoch_key.desc())
                .limit(1)
            ).first()
            summaries = s.scalars(
                select(StationSummary)
                .where(StationSummary.network_id == net.id)
                .order_by(StationSummary.station)
            ).all()
            rows = {r.station: r for r in _latest_rows(s, net.id, summaries)}
            lasts = [(rows[x.station], x) for x in summaries]
            reference = _reference_out(s, net)
        where = self._expected(net)  # read once: the velocities and the plan
        expected = where if net.reference is not None else None
        model = expected if isinstance(expected, ReferenceModel) else None
        fitted = {m.station: m for m in model.stations} if model is not None else {}
        supplied = (
            expected.velocities_enu_mm_per_yr()
            if isinstance(expected, SolutionReference | VelocityTable)
            else {}
        )
        stations = []
        for last, summary in lasts:
            here = latest is not None and last.epoch_key == latest.epoch_key
            out = StationStatusOut(
                id=last.station,
                state=cast(State, last.state) if here else "no_data",
                raw_state=cast(State, last.raw_state or last.state) if here else None,
                epoch=last.epoch,
                displacement_enu_mm=_displacement_mm(last) if here else [None, None, None],
                sigma_enu_mm=_sigma_mm(last) if here else [None, None, None],
                p_value=last.p_value if here else None,
            )
            station_model = fitted.get(last.station)
            span = summary.t_max - summary.t_min
            if isinstance(station_model, TrajectoryReference):
                v, sv = station_model.velocity_enu_mm_per_yr
                out.velocity_enu_mm_per_yr, out.velocity_sigma_enu_mm_per_yr = (
                    v.tolist(),
                    sv.tolist(),
                )
                fitted_on = (
                    "training window"
                    if reference.fitted_epoch is None or reference.refit_every_days is None
                    else f"refitted at {reference.fitted_epoch:.4f} on the epochs before it"
                )
                noise = station_model.trajectory.noise_model
                out.velocity_model = f"trajectory, {noise} noise, {fitted_on}"
            elif last.station in supplied:
                v, sv = supplied[last.station]
                out.velocity_enu_mm_per_yr = v.tolist()
                out.velocity_sigma_enu_mm_per_yr = sv.tolist()
                out.velocity_model = (
                    "supplied: the reference SINEX's VELX/VELY/VELZ"
                    if isinstance(expected, SolutionReference)
                    else "supplied: the reference velocity table's ve/vn/vu_mm_per_yr"
                )
            elif summary.count >= MIN_TREND_EPOCHS and span > 0:
                sw, swt, swtt, swy, swyt, swyy = np.array(summary.sums).reshape(6, 3)
                count = np.full(3, summary.count)
                trend = trend_from_sums(count, sw, swt, swtt, swy, swyt, swyy, span)
                out.velocity_enu_mm_per_yr = trend.velocity_mm_per_yr.tolist()
                out.velocity_sigma_enu_mm_per_yr = trend.sigma_mm_per_yr.tolist()
                out.velocity_model = "linear trend of the displacements (white noise)"
            stations.append(out)
        for station, why in model.no_model.items() if model is not None else ():
            stations.append(
                StationStatusOut(
                    id=station,
                    state="no_model",
                    reason=why,
                    epoch=None,
                    displacement_enu_mm=[None, None, None],
                    sigma_enu_mm=[None, None, None],
                    p_value=None,
                )
            )
        _place(stations, where, None if latest is None else latest.epoch)
        stations.sort(key=lambda st: st.id)
        return StatusOut(
            reference=reference,
            reference_epoch=net.reference_epoch,
            latest_epoch=None if latest is None else latest.epoch,
            axes=None if latest is None else latest.axes,
            stations=stations,
            parameters=None if latest is None else latest.parameters,
        )

    def timeseries(
        self, network_id: str, station: str, start: float | None, end: float | None
    ) -> SeriesOut:
        with self.db.session() as s:
            net = self._row(s, network_id)
            c = StationEpoch
            query = select(
                c.epoch,
                c.displacement_1_mm,
                c.displacement_2_mm,
                c.displacement_3_mm,
                c.sigma_1_mm,
                c.sigma_2_mm,
                c.sigma_3_mm,
                c.state,
                c.raw_state,
            ).where(c.network_id == network_id, c.station == station)
            if start is not None:
                query = query.where(c.epoch_key >= epoch_key(start))
            if end is not None:
                query = query.where(c.epoch_key <= epoch_key(end))
            # plain rows, not ORM objects: a decade of daily epochs is 3,650 of them
            rows = s.execute(query.order_by(c.epoch_key)).all()
            axes = s.scalar(
                select(NetworkEpoch.axes).where(
                    NetworkEpoch.network_id == network_id, NetworkEpoch.axes.is_not(None)
                )
            )
        if not rows and start is None and end is None:
            raise NotFoundError(f"no station {station!r} in the network")
        epochs = np.array([r[0] for r in rows])
        track = None
        where = self._expected(net) if len(rows) else None
        if where is not None:
            shown = (
                epochs
                if len(epochs) <= MAX_TRACK_EPOCHS
                else np.linspace(epochs[0], epochs[-1], MAX_TRACK_EPOCHS)
            )
            track = expected_track(where, station, shown, axes=cast(LocalAxes, axes or "enu"))
        if track is not None:
            offset = np.column_stack([np.interp(epochs, track.epochs, c) for c in track.offset_m.T])
            positions = (1e3 * offset + np.array([r[1:4] for r in rows])).tolist()
        # the values come from our own table: built without re-validation
        return SeriesOut.model_construct(
            station=station,
            axes=cast(LocalAxes | None, axes),  # written from an analysis: enu or xyz
            points=[
                SeriesPoint.model_construct(
                    epoch=r[0],
                    displacement_enu_mm=[r[1], r[2], r[3]],
                    sigma_enu_mm=[r[4], r[5], r[6]],
                    position_enu_mm=None if track is None else positions[k],
                    state=cast(State, r[7]),  # written from the state rules
                    raw_state=cast(State, r[8] or r[7]),
                )
                for k, r in enumerate(rows)
            ],
            expected=None
            if track is None
            else ExpectedSeriesOut.model_construct(
                model=(net.reference or {}).get("model", "epoch"),
                epochs=track.epochs.tolist(),
                offset_enu_mm=(1e3 * track.offset_m).tolist(),
                sigma_enu_mm=(1e3 * track.sigma_m).tolist(),
            ),
        )

    def parameters(self, network_id: str) -> ParametersOut:
        with self.db.session() as s:
            self._row(s, network_id)
            rows = s.scalars(
                select(NetworkEpoch)
                .where(NetworkEpoch.network_id == network_id, NetworkEpoch.parameters.is_not(None))
                .order_by(NetworkEpoch.epoch_key)
            ).all()
        return ParametersOut(
            parameter_names=list(PARAMETER_NAMES),
            points=[
                ParametersPoint(
                    epoch=r.epoch,
                    parameters=r.parameters["parameters"],
                    sigmas=r.parameters["sigmas"],
                    centroid_displacement_m=r.parameters["centroid_displacement_m"],
                    centroid_sigma_m=r.parameters["centroid_sigma_m"],
                )
                for r in rows
                if r.parameters is not None
            ],
        )

    def alerts(self, network_id: str) -> list[AlertOut]:
        with self.db.session() as s:
            self._row(s, network_id)
            rows = s.scalars(
                select(Alert)
                .where(Alert.network_id == network_id)
                .order_by(Alert.epoch, Alert.station)
            ).all()
        return [alert_out(a) for a in rows]

    def report(self, network_id: str) -> MonitoringReport:
        """What :func:`geodesy.report.monitoring.render_monitoring_html` draws of a network."""
        net = self.get(network_id)
        status = self.status(network_id)
        params = self.parameters(network_id)
        series = [
            self.timeseries(network_id, st.id, None, None)
            for st in status.stations
            if st.state != "no_model"  # no row: the station has no expected position
        ]
        ref = net.reference
        described = {
            "epoch": "",
            "mean": "each station's mean position over the training window",
            "trajectory": f"each station's trajectory ({ref.noise} noise) fitted over the "
            "training window, predicted at each epoch",
            "velocities": "the supplied positions and velocities (a SINEX or a station "
            "velocity table), propagated to each epoch",
        }[ref.model]
        if ref.training_start is not None and ref.training_end is not None:
            described += f" ({ref.training_start:.4f}-{ref.training_end:.4f})"
        return MonitoringReport(
            reference=described,
            name=net.name,
            axes=AXES_LABELS[status.axes or "enu"],
            thresholds=_thresholds(net.thresholds.model_dump()),
            reference_epoch_yr=status.reference_epoch,
            latest_epoch_yr=status.latest_epoch,
            stations=[
                StationStatus(
                    id=st.id,
                    state=st.state,
                    epoch_yr=st.epoch,
                    displacement_mm=_vector(st.displacement_enu_mm),
                    sigma_mm=_vector(st.sigma_enu_mm),
                    p_value=st.p_value,
                    velocity_mm_per_yr=_vector(st.velocity_enu_mm_per_yr),
                    velocity_sigma_mm_per_yr=_vector(st.velocity_sigma_enu_mm_per_yr),
                )
                for st in status.stations
            ],
            series=[
                StationSeries(
                    station=x.station,
                    epochs_yr=np.array([p.epoch for p in x.points]),
                    displacement_mm=np.array([p.displacement_enu_mm for p in x.points]).reshape(
                        -1, 3
                    ),
                    sigma_mm=np.array([p.sigma_enu_mm for p in x.points]).reshape(-1, 3),
                    states=tuple(p.state for p in x.points),
                )
                for x in series
            ],
            tracks={
                x.station: StationTrack(
                    position_mm=np.array([p.position_enu_mm for p in x.points], dtype=float),
                    expected_epochs_yr=np.array(x.expected.epochs),
                    expected_mm=np.array(x.expected.offset_enu_mm),
                    expected_sigma_mm=np.array(x.expected.sigma_enu_mm),
                )
                for x in series
                if x.expected is not None and x.points
            },
            training_yr=None
            if ref.training_start is None or ref.training_end is None
            else (ref.training_start, ref.training_end),
            parameter_epochs_yr=np.array([p.epoch for p in params.points]),
            parameters=np.array([p.parameters for p in params.points]).reshape(-1, 7),
            parameter_sigmas=np.array([p.sigmas for p in params.points]).reshape(-1, 7),
            alerts=[
                AlertRecord(
                    station=a.station,
                    epoch_yr=a.epoch,
                    previous_state=a.previous_state,
                    state=a.state,
                    displacement_mm=np.array(a.displacement_enu_mm),
                )
                for a in self.alerts(network_id)
            ],
        )
