"""Monitoring networks: epochs arrive over time, each analysed against the reference epoch.

Every epoch is stored as a dataset; its analysis (:func:`geodesy.analyze_deformation`
with the network's options) gives one row per station in ``station_epochs`` (indexed
by network, station and epoch, so a time series is one query) and the alerts of the
stations whose state changed from their state at the nearest earlier epoch
(:mod:`geodesy.monitoring` defines the states). An ingest that fails leaves nothing:
its dataset is removed, and the epoch, station and alert rows are written in one
transaction.
"""

from __future__ import annotations

import csv
import io
import uuid
from collections.abc import Callable, Iterable, Sequence
from functools import partial
from typing import Any, cast

import numpy as np
from sqlalchemy import delete as sa_delete
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.db import Alert, Database, Network, NetworkEpoch, StationEpoch, StationSummary, now
from app.errors import ProblemError, library_problem, named_library_problem
from app.schemas import (
    AlertOut,
    EpochIngestOut,
    EpochSummary,
    GlobalTestOut,
    NetworkIn,
    NetworkOut,
    ParametersOut,
    ParametersPoint,
    SeriesOut,
    SeriesPoint,
    StationStatusOut,
    StatusOut,
)
from app.services.datasets import DatasetStore, _utc, read_stored_epoch
from geodesy._typing import FloatArray
from geodesy.deformation import DeformationResult
from geodesy.epochs import parse_epoch
from geodesy.exceptions import GeodesyError
from geodesy.frames import AXES_LABELS, LocalAxes
from geodesy.io import TIME_SERIES_FORMATS
from geodesy.monitoring import (
    MIN_TREND_EPOCHS,
    State,
    StationSeries,
    Thresholds,
    station_states,
    trend_from_sums,
)
from geodesy.options import AnalysisOptions
from geodesy.pairing import pair_epochs
from geodesy.report.monitoring import AlertRecord, MonitoringReport, StationStatus
from geodesy.reprocess import EpochAnalysis, analyze_epochs
from geodesy.similarity import PARAMETER_NAMES
from geodesy.stations import StationSet

EPOCH_KEY_PER_YEAR = 100_000
"""Epochs closer than 1e-5 yr (5 minutes) are the same epoch."""


def epoch_key(epoch: float) -> int:
    return round(epoch * EPOCH_KEY_PER_YEAR)


def _thresholds(t: dict[str, Any]) -> Thresholds:
    """The library's levels from a network's ``thresholds`` (as stored, mm)."""
    return Thresholds(
        t["horizontal_mm"]["warning"],
        t["horizontal_mm"]["alarm"],
        t["vertical_mm"]["warning"],
        t["vertical_mm"]["alarm"],
    )


class NetworkService:
    """Networks, their epochs, states, series and alerts, in the service's database."""

    def __init__(
        self,
        db: Database,
        store: DatasetStore,
        max_stations: int,
        notify: Callable[[dict[str, Any]], None],
    ) -> None:
        """``notify(payload)`` queues the webhook delivery of new alerts (never blocks)."""
        self.db, self.store, self.max_stations, self.notify = db, store, max_stations, notify

    # --- networks -------------------------------------------------------------------------

    def create(self, req: NetworkIn) -> NetworkOut:
        options = AnalysisOptions.from_mapping(req.options.model_dump())
        ref_dataset = ref_epoch = None
        if req.reference is not None:
            sset = self.store.stations(req.reference.dataset, req.reference.epoch)
            ref_epoch = _epoch_of(sset.epoch, req.reference.epoch, "reference")
            ref_dataset = req.reference.dataset
        net = Network(
            id=uuid.uuid4().hex,
            name=req.name,
            options=options.as_dict(),
            thresholds=req.thresholds.model_dump(),
            reference_dataset=ref_dataset,
            reference_epoch=ref_epoch,
            webhook_url=req.webhook_url,
        )
        self.db.write(lambda s: s.add(net))
        return self.get(net.id)

    def _row(self, s: Session, network_id: str) -> Network:
        net = s.get(Network, network_id) if len(network_id) <= 32 else None
        if net is None:
            raise ProblemError(404, "Not found", f"no network {network_id!r}")
        return net

    def _out(self, s: Session, net: Network) -> NetworkOut:
        count = s.scalar(
            select(func.count()).select_from(NetworkEpoch).where(NetworkEpoch.network_id == net.id)
        )
        return NetworkOut(
            id=net.id,
            name=net.name,
            options=net.options,
            thresholds=net.thresholds,
            reference_dataset=net.reference_dataset,
            reference_epoch=net.reference_epoch,
            webhook_url=net.webhook_url,
            epochs=int(count or 0) + (0 if _reference_has_row(s, net) else 1),
            created=_utc(net.created).isoformat(),
        )

    def get(self, network_id: str) -> NetworkOut:
        with self.db.session() as s:
            return self._out(s, self._row(s, network_id))

    def by_name(self, name: str) -> NetworkOut:
        """The one network called ``name`` (the command line names networks).

        Raises
        ------
        ProblemError
            404 none, 409 several networks of that name (the service allows it).
        """
        with self.db.session() as s:
            nets = s.scalars(select(Network).where(Network.name == name)).all()
            if len(nets) > 1:
                ids = ", ".join(n.id for n in nets)
                raise ProblemError(
                    409, "Conflict", f"{len(nets)} networks are named {name!r} (ids {ids})"
                )
            if not nets:
                raise ProblemError(404, "Not found", f"no network named {name!r}")
            return self._out(s, nets[0])

    def all(self) -> list[NetworkOut]:
        with self.db.session() as s:
            nets = s.scalars(select(Network).order_by(Network.created, Network.id)).all()
            return [self._out(s, n) for n in nets]

    # --- ingest ---------------------------------------------------------------------------

    def ingest(
        self, network_id: str, add_dataset: Callable[[], str], epoch_text: str | None
    ) -> EpochIngestOut:
        """Store an epoch (``add_dataset`` stores it and returns its id) and analyse it.

        Raises
        ------
        ProblemError
            404 no network, 409 an epoch already there, 422 bad data (nothing is kept).
        """
        with self.db.session() as s:
            net = self._row(s, network_id)
        dataset = add_dataset()
        try:
            return self._ingest(net, dataset, epoch_text)
        except BaseException:
            self.store.delete(dataset)
            raise

    def ingest_many(
        self,
        network_id: str,
        add_datasets: Sequence[Callable[[], str]],
        epoch_text: str | None,
        *,
        scheduler: str | None = None,
        progress: Callable[[int], object] | None = None,
    ) -> list[EpochIngestOut | Exception]:
        """:meth:`ingest` of several epochs (a backfill): for each, what ingest returns or
        the error it raised, in the order given.

        Until the network has a reference the epochs go one by one (the first becomes
        it). The rest are stored, then analysed as chunks of
        :func:`geodesy.reprocess.analyze_epochs`, as the tasks of the Dask ``scheduler``
        when one is given; the writes (states, alerts, series) then go in the order
        given, exactly as ingesting the epochs one by one would. ``progress`` is called
        with a count of steps done: two per epoch, its analysis and its write.
        """
        outcomes: list[EpochIngestOut | Exception | None] = [None] * len(add_datasets)
        tick = progress or (lambda count: None)
        k = 0
        while k < len(add_datasets) and self.get(network_id).reference_epoch is None:
            outcomes[k] = _outcome(partial(self.ingest, network_id, add_datasets[k], epoch_text))
            tick(2)
            k += 1
        stored: dict[str, str] = {}
        for i in range(k, len(add_datasets)):
            try:
                stored[str(i)] = add_datasets[i]()
            except Exception as err:
                outcomes[i] = err
                tick(2)
        if not stored:  # every file went one by one, or failed to be stored
            return [o for o in outcomes if o is not None]
        with self.db.session() as s:
            net = self._row(s, network_id)
        try:
            reference = self._reference(net)
            epochs = {key: (self.store.files(ds), epoch_text) for key, ds in stored.items()}
            analyses = analyze_epochs(
                reference,
                list(epochs),
                partial(read_stored_epoch, epochs, self.max_stations),
                AnalysisOptions.from_mapping(net.options),
                scheduler=scheduler,
                progress=tick,
            )
        except BaseException:
            for ds in stored.values():
                self.store.delete(ds)
            raise
        for analysis in analyses:
            ds = stored[analysis.key]
            try:
                outcomes[int(analysis.key)] = self._ingest(net, ds, epoch_text, analysis)
            except Exception as err:
                self.store.delete(ds)
                outcomes[int(analysis.key)] = err
            tick(1)
        return [o for o in outcomes if o is not None]

    def _ingest(
        self,
        net: Network,
        dataset: str,
        epoch_text: str | None,
        analysis: EpochAnalysis | None = None,
    ) -> EpochIngestOut:
        if analysis is not None and analysis.result is not None:
            # read and checked by the analysis (read_stored_epoch): no second parse
            count, data_epoch = analysis.n_stations, analysis.epoch
        else:
            sset = self.store.stations(dataset, epoch_text)
            count, data_epoch = len(sset), sset.epoch
        if count > self.max_stations:
            raise ProblemError(
                422, "Too many stations", f"{count} stations, the limit is {self.max_stations}"
            )
        epoch = _epoch_of(data_epoch, epoch_text, "epoch")
        key = epoch_key(epoch)
        with self.db.session() as s:
            taken = s.get(NetworkEpoch, (net.id, key)) is not None
        if taken or (net.reference_epoch is not None and epoch_key(net.reference_epoch) == key):
            raise ProblemError(
                409, "Conflict", f"network {net.name!r} already has the epoch {epoch:.5f}"
            )
        if net.reference_dataset is None:  # the first epoch becomes the reference
            self.db.write(lambda s: self._set_reference(s, net.id, dataset, epoch, key))
            return EpochIngestOut(epoch=epoch, dataset=dataset, analysis=None, alerts=[])
        if analysis is None:
            result = self._analyze(net, sset)
        elif analysis.result is None:
            raise ProblemError(
                **named_library_problem(analysis.error_type or "", analysis.error or "")
            )
        else:
            result = analysis.result
        states = station_states(result, _thresholds(net.thresholds))
        sim = result.similarity
        parameters = {
            "parameters": sim.parameters.tolist(),
            "sigmas": sim.reported_sigmas.tolist(),
            "centroid_displacement_m": sim.centroid_displacement.tolist(),
            "centroid_sigma_m": (
                sim.centroid_displacement_sigma * np.sqrt(sim.reported_factor)
            ).tolist(),
            "stable_ids": list(result.stable_ids),
            "moved_ids": list(result.moved_ids),
            "decided": result.decided,
        }

        def write(s: Session) -> list[Alert]:
            redecided.clear()  # write() runs again if SQLite was locked
            ids = [st.id for st in states]
            summaries = {
                x.station: x
                for x in s.scalars(
                    select(StationSummary).where(
                        StationSummary.network_id == net.id, StationSummary.station.in_(ids)
                    )
                )
            }
            backfill = any(x.latest_key > key for x in summaries.values())
            if backfill:  # the nearest earlier epoch is somewhere in the series
                earlier = _neighbours(s, net.id, key, ids, later=False)
                previous = {r.station: r.state for r in earlier}
            else:  # in order: each station's state at its latest epoch, from its summary
                previous = {x.station: x.latest_state for x in summaries.values()}
            s.add(
                NetworkEpoch(
                    network_id=net.id,
                    epoch_key=key,
                    epoch=epoch,
                    dataset_id=dataset,
                    parameters=parameters,
                    axes=result.axes,
                )
            )
            alerts = []
            for st in states:
                d, sd = st.displacement_mm, st.sigma_mm
                s.add(
                    StationEpoch(
                        network_id=net.id,
                        station=st.id,
                        epoch_key=key,
                        epoch=epoch,
                        state=st.state,
                        d1_mm=float(d[0]),
                        d2_mm=float(d[1]),
                        d3_mm=float(d[2]),
                        s1_mm=float(sd[0]),
                        s2_mm=float(sd[1]),
                        s3_mm=float(sd[2]),
                        p_value=st.p_value,
                    )
                )
                before = previous.get(st.id, "ok")
                if st.state != before:
                    alerts.append(new_alert(st.id, epoch, st.state, before, d.tolist()))
                _accumulate(summaries, s, net, st.id, key, st.state, epoch - origin, d, sd)
            s.add_all(alerts)
            if not backfill:
                return alerts
            # a backfilled epoch is the new "previous" of the next later epoch: its alerts
            # are decided again, so that the alerts are the transitions in epoch order
            new_state = {st.id: st.state for st in states}
            for later in _neighbours(s, net.id, key, ids, later=True):
                s.execute(
                    sa_delete(Alert).where(
                        Alert.network_id == net.id,
                        Alert.station == later.station,
                        Alert.epoch == later.epoch,
                    )
                )
                if later.state != new_state[later.station]:
                    redecided.append(
                        new_alert(
                            later.station,
                            later.epoch,
                            later.state,
                            new_state[later.station],
                            _d(later),
                        )
                    )
            s.add_all(redecided)
            return alerts

        def new_alert(station: str, at: float, state: str, before: str, d_mm: list[float]) -> Alert:
            return Alert(
                id=uuid.uuid4().hex,
                network_id=net.id,
                station=station,
                epoch=at,
                state=state,
                previous_state=before,
                displacement_mm=d_mm,
                created=now(),
                delivery="pending" if net.webhook_url else "none",
                delivery_attempts=0,
            )

        redecided: list[Alert] = []
        origin = net.reference_epoch or epoch
        alerts = self.db.write(write)
        if net.webhook_url and (alerts or redecided):
            self.notify({"network": net.id, "alerts": [a.id for a in (*alerts, *redecided)]})
        summary = EpochSummary(
            decided=result.decided,
            stable_ids=list(result.stable_ids),
            moved_ids=list(result.moved_ids),
            global_test=GlobalTestOut(**vars(result.global_test)),
            parameters=parameters["parameters"],
            sigmas=parameters["sigmas"],
        )
        return EpochIngestOut(
            epoch=epoch, dataset=dataset, analysis=summary, alerts=[alert_out(a) for a in alerts]
        )

    def _set_reference(self, s: Session, network_id: str, dataset: str, epoch: float, key: int):
        net = s.get(Network, network_id)
        if net is None or net.reference_dataset is not None:  # another request was first
            raise ProblemError(409, "Conflict", "the network's reference epoch was just set")
        net.reference_dataset, net.reference_epoch = dataset, epoch
        s.add(NetworkEpoch(network_id=network_id, epoch_key=key, epoch=epoch, dataset_id=dataset))

    def _reference(self, net: Network) -> StationSet:
        """The stations of the network's reference epoch."""
        row = self.store.get_row(net.reference_dataset or "")
        ref_epoch = str(net.reference_epoch) if row.format in TIME_SERIES_FORMATS else None
        return self.store.stations(row.id, ref_epoch)

    def _analyze(self, net: Network, sset: StationSet) -> DeformationResult:
        reference = self._reference(net)
        try:
            pair = pair_epochs(reference, sset)
            return pair.analyze(AnalysisOptions.from_mapping(net.options))
        except GeodesyError as err:
            raise ProblemError(**library_problem(err)) from None

    # --- queries --------------------------------------------------------------------------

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
        stations = []
        for last, summary in lasts:
            here = latest is not None and last.epoch_key == latest.epoch_key
            out = StationStatusOut(
                id=last.station,
                state=last.state if here else "no_data",
                epoch=last.epoch,
                displacement_enu_mm=_d(last) if here else [None, None, None],
                sigma_enu_mm=_s(last) if here else [None, None, None],
                p_value=last.p_value if here else None,
            )
            span = summary.t_max - summary.t_min
            if summary.count >= MIN_TREND_EPOCHS and span > 0:
                sw, swt, swtt, swy, swyt, swyy = np.array(summary.sums).reshape(6, 3)
                count = np.full(3, summary.count)
                trend = trend_from_sums(count, sw, swt, swtt, swy, swyt, swyy, span)
                out.velocity_enu_mm_per_yr = trend.velocity_mm_per_yr.tolist()
                out.velocity_sigma_enu_mm_per_yr = trend.sigma_mm_per_yr.tolist()
            stations.append(out)
        return StatusOut(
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
            self._row(s, network_id)
            c = StationEpoch
            query = select(
                c.epoch, c.d1_mm, c.d2_mm, c.d3_mm, c.s1_mm, c.s2_mm, c.s3_mm, c.state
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
            raise ProblemError(404, "Not found", f"no station {station!r} in the network")
        # the values come from our own table: built without re-validation
        return SeriesOut.model_construct(
            station=station,
            axes=cast(LocalAxes | None, axes),  # written from an analysis: enu or xyz
            points=[
                SeriesPoint.model_construct(
                    epoch=r[0],
                    displacement_enu_mm=[r[1], r[2], r[3]],
                    sigma_enu_mm=[r[4], r[5], r[6]],
                    state=r[7],
                )
                for r in rows
            ],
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
        series = [self.timeseries(network_id, st.id, None, None) for st in status.stations]
        return MonitoringReport(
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
                    states=tuple(cast(State, p.state) for p in x.points),
                )
                for x in series
            ],
            parameter_epochs_yr=np.array([p.epoch for p in params.points]),
            parameters=np.array([p.parameters for p in params.points]).reshape(-1, 7),
            parameter_sigmas=np.array([p.sigmas for p in params.points]).reshape(-1, 7),
            alerts=[
                AlertRecord(
                    station=a.station,
                    epoch_yr=a.epoch,
                    previous_state=cast(State, a.previous_state),
                    state=cast(State, a.state),
                    displacement_mm=np.array(a.displacement_enu_mm),
                )
                for a in self.alerts(network_id)
            ],
        )


def _outcome(ingest: Callable[[], EpochIngestOut]) -> EpochIngestOut | Exception:
    """What ``ingest()`` returns, or the error it raised."""
    try:
        return ingest()
    except Exception as err:
        return err


def _vector(v: Sequence[float | None] | None) -> FloatArray | None:
    """A (3,) array, or None for a missing vector (no data at the latest epoch)."""
    if v is None or any(x is None for x in v):
        return None
    return np.array(v, dtype=float)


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


def _reference_has_row(s: Session, net: Network) -> bool:
    """True when the reference is an ingested epoch (or there is none yet): counted already."""
    if net.reference_epoch is None:
        return True
    return s.get(NetworkEpoch, (net.id, epoch_key(net.reference_epoch))) is not None


def _epoch_of(data_epoch: float | None, given: str | None, label: str) -> float:
    """The epoch ``given`` (text), else the one the data give (decimal year)."""
    if given is not None:
        return parse_epoch(given)
    epoch = data_epoch
    if epoch is None:
        raise ProblemError(
            422,
            "Invalid request",
            f"{label}: the file gives no epoch; send the form field or JSON member 'epoch'",
            field="epoch",
        )
    return epoch


def _neighbours(
    s: Session, network_id: str, key: int, stations: list[str], *, later: bool
) -> list[StationEpoch]:
    """Each station's row at its nearest epoch before ``key`` (or after, ``later``)."""
    nearest = func.min(StationEpoch.epoch_key) if later else func.max(StationEpoch.epoch_key)
    side = StationEpoch.epoch_key > key if later else StationEpoch.epoch_key < key
    picked = (
        select(StationEpoch.station, nearest.label("k"))
        .where(StationEpoch.network_id == network_id, side)
        .group_by(StationEpoch.station)
        .subquery()
    )
    rows = s.scalars(
        select(StationEpoch)
        .join(
            picked,
            (StationEpoch.station == picked.c.station) & (StationEpoch.epoch_key == picked.c.k),
        )
        .where(StationEpoch.network_id == network_id)
    ).all()
    wanted = set(stations)
    return [r for r in rows if r.station in wanted]


def _latest_rows(
    s: Session, network_id: str, summaries: Iterable[StationSummary]
) -> list[StationEpoch]:
    """The rows of the stations' latest epochs, by primary key (no scan of the series)."""
    keys = [(x.station, x.latest_key) for x in summaries]
    if not keys:
        return []
    # a lookup by primary key each: the planners scanned the network's rows for a join,
    # a row-value IN or an OR of the same keys (measured on SQLite at 900 epochs)
    found = (s.get(StationEpoch, (network_id, station, key)) for station, key in keys)
    return [r for r in found if r is not None]


def _accumulate(
    summaries: dict[str, StationSummary],
    s: Session,
    net: Network,
    station: str,
    key: int,
    state: str,
    t: float,
    d: np.ndarray,
    sd: np.ndarray,
) -> None:
    """Add one epoch (``t`` yr from the reference, d and sd in mm, the station's ``state``
    there) to a station's summary."""
    w = np.where(sd > 0, 1.0 / np.where(sd > 0, sd, 1.0) ** 2, 0.0)  # no weight for sigma 0
    add = np.concatenate([w, w * t, w * t * t, w * d, w * d * t, w * d * d])
    x = summaries.get(station)
    if x is None:
        x = StationSummary(
            network_id=net.id,
            station=station,
            latest_key=key,
            latest_state=state,
            count=0,
            t_min=t,
            t_max=t,
            sums=[0.0] * 18,
        )
        s.add(x)
        summaries[station] = x
    x.sums = (np.asarray(x.sums) + add).tolist()
    x.count += 1
    x.t_min, x.t_max = min(x.t_min, t), max(x.t_max, t)
    if key >= x.latest_key:
        x.latest_key, x.latest_state = key, state


def _d(r: StationEpoch) -> list[float]:
    return [r.d1_mm, r.d2_mm, r.d3_mm]


def _s(r: StationEpoch) -> list[float]:
    return [r.s1_mm, r.s2_mm, r.s3_mm]


def alert_out(a: Alert) -> AlertOut:
    return AlertOut(
        station=a.station,
        epoch=a.epoch,
        state=a.state,
        previous_state=a.previous_state,
        displacement_enu_mm=list(a.displacement_mm),
        created=_utc(a.created).isoformat(),
        delivery=a.delivery,
        delivery_attempts=a.delivery_attempts,
    )
