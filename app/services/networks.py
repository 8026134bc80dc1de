"""Monitoring networks: epochs arrive over time, each analysed against the network's
reference (one reference epoch, or each station's expected position from a reference
model, :mod:`geodesy.monitoring.reference`).

Every epoch is stored as a dataset; its analysis (:func:`geodesy.analyze_deformation`
with the network's options) gives one row per station in ``station_epochs`` (indexed
by network, station and epoch, so a time series is one query) with the raw state of the
epoch and the held one (:func:`geodesy.monitoring.hold_states` with the network's
persistence), and the alerts of the stations whose held state changed. This module
stores what the library decides. An ingest that fails leaves nothing: its dataset is
removed, and the epoch, station and alert rows are written in one transaction. A model
is fitted when the first epoch after its training window arrives, and again when an
epoch inside the window arrives later: every stored epoch is then analysed anew.
"""

from __future__ import annotations

import csv
import io
import secrets
import uuid
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import Any, TypeVar, cast

import numpy as np
from sqlalchemy import delete as sa_delete
from sqlalchemy import func, insert, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.db import (
    Alert,
    Database,
    Network,
    NetworkEpoch,
    ReferenceModelRow,
    StationEpoch,
    StationSummary,
    now,
)
from app.schemas import (
    AlertOut,
    EpochIngestOut,
    EpochSummary,
    ExpectedSeriesOut,
    GlobalTestOut,
    NetworkIn,
    NetworkOut,
    ParametersOut,
    ParametersPoint,
    PersistenceIn,
    ReferenceIn,
    ReferenceOut,
    SeriesFileOut,
    SeriesImportOut,
    SeriesOut,
    SeriesPoint,
    StationStatusOut,
    StatusOut,
)
from app.services.datasets import (
    DatasetFiles,
    DatasetStore,
    _utc,
    is_time_series,
    read_stored_epoch,
    uploaded_names,
)
from app.services.errors import (
    BusyError,
    ConflictError,
    InvalidReferenceError,
    InvalidRequestError,
    InvalidWebhookError,
    LibraryError,
    NotFoundError,
    TooManyStationsError,
)
from app.services.webhooks import IPNetwork, WebhookTargetError, check_target
from geodesy._typing import FloatArray
from geodesy.deformation import DeformationResult
from geodesy.epochs import parse_epoch
from geodesy.exceptions import GeodesyError
from geodesy.frames import AXES_LABELS, LocalAxes, plan_coordinates
from geodesy.io import read_sinex
from geodesy.monitoring import (
    MIN_TREND_EPOCHS,
    SEVERITY,
    AlignRule,
    ExpectedPositions,
    Held,
    Persistence,
    ReferenceModel,
    SolutionReference,
    State,
    StationSeries,
    Thresholds,
    TrainingWindow,
    TrajectoryReference,
    VelocityTable,
    align_series,
    expected_track,
    hold_states,
    reanalyze,
    refit_due,
    refit_model,
    station_states,
    trend_from_sums,
)
from geodesy.options import AnalysisOptions
from geodesy.pairing import pair_epochs
from geodesy.report.monitoring import (
    AlertRecord,
    MonitoringReport,
    StationStatus,
    StationTrack,
)
from geodesy.reprocess import EpochAnalysis, analyze_epochs
from geodesy.similarity import PARAMETER_NAMES
from geodesy.stations import StationSet
from geodesy.timeseries import TimeSeries, read_series

T = TypeVar("T")
_ANY_MODEL = object()
"""For :meth:`NetworkService._write`: no model check."""
STALE_RETRIES = 5
"""Times an ingest is computed again when a concurrent one changed the network first."""


class _StaleError(Exception):
    """What a write was computed from changed before it got the network's lock."""


MAX_TRACK_EPOCHS = 400
"""Most epochs a series' expected track is given at (it is smooth: a year is 60 of them,
and the positions are interpolated on it)."""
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
        webhook_allow: Sequence[IPNetwork] = (),
    ) -> None:
        """``notify(payload)`` queues the webhook delivery of new alerts (never blocks);
        ``webhook_allow``: the non-public networks webhooks may go to."""
        self.db, self.store, self.max_stations, self.notify = db, store, max_stations, notify
        self.webhook_allow = tuple(webhook_allow)
        self._models: dict[str, tuple[tuple[int, float], ReferenceModel]] = {}
        self._solutions: dict[str, SolutionReference | VelocityTable] = {}
        self._references: dict[tuple[str, str | None], StationSet] = {}

    # --- networks -------------------------------------------------------------------------

    def create(self, req: NetworkIn) -> NetworkOut:
        """Store a new network; the answer carries its webhook secret, this once."""
        options = AnalysisOptions.from_mapping(req.options.model_dump())
        if req.webhook_url is not None:
            try:
                check_target(req.webhook_url, self.webhook_allow)
            except WebhookTargetError as err:
                raise InvalidWebhookError(str(err), field="webhook_url") from None
        ref = req.reference or ReferenceIn()
        ref_dataset = ref_epoch = None
        stored: dict[str, Any] | None = None
        if ref.model == "epoch" and ref.dataset is not None:
            sset = self.store.stations(ref.dataset, ref.epoch)
            ref_epoch = _epoch_of(sset.epoch, ref.epoch, "reference")
            ref_dataset = ref.dataset
        elif ref.model == "velocities" and ref.dataset is not None:
            self._solution(ref.dataset)  # a SINEX with every site's velocities, or an error
            stored = {"model": "velocities", "dataset": ref.dataset}
            ref_dataset = ref.dataset  # its positions draw the dashboard's plan
        elif ref.training is not None:
            window = ref.training.window()
            stored = {
                "model": ref.model,
                "training": {"start": window.start, "end": window.end},
                "noise": ref.noise,
            }
            if ref.refit_every_days is not None:
                stored["refit_every_days"] = ref.refit_every_days
        net = Network(
            id=uuid.uuid4().hex,
            name=req.name,
            options=options.as_dict(),
            thresholds=req.thresholds.model_dump(),
            reference_dataset=ref_dataset,
            reference_epoch=ref_epoch,
            reference=stored,
            persistence=req.persistence.model_dump(),
            webhook_url=req.webhook_url,
            webhook_secret=None if req.webhook_url is None else secrets.token_hex(32),
        )
        self.db.write(lambda s: s.add(net))
        return self.get(net.id).model_copy(update={"webhook_secret": net.webhook_secret})

    def _row(self, s: Session, network_id: str) -> Network:
        net = s.get(Network, network_id) if len(network_id) <= 32 else None
        if net is None:
            raise NotFoundError(f"no network {network_id!r}")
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
            reference=_reference_out(s, net),
            persistence=PersistenceIn(**_persistence(net).__dict__),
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
        NotFoundError
            No network of that name.
        ConflictError
            Several networks of that name (the service allows it).
        """
        with self.db.session() as s:
            nets = s.scalars(select(Network).where(Network.name == name)).all()
            if len(nets) > 1:
                ids = ", ".join(n.id for n in nets)
                raise ConflictError(f"{len(nets)} networks are named {name!r} (ids {ids})")
            if not nets:
                raise NotFoundError(f"no network named {name!r}")
            return self._out(s, nets[0])

    def all(self) -> list[NetworkOut]:
        with self.db.session() as s:
            nets = s.scalars(select(Network).order_by(Network.created, Network.id)).all()
            return [self._out(s, n) for n in nets]

    # --- ingest ---------------------------------------------------------------------------

    def ingest(
        self,
        network_id: str,
        add_dataset: Callable[[], str],
        epoch_text: str | None,
        *,
        scheduler: str | None = None,
    ) -> EpochIngestOut:
        """Store an epoch (``add_dataset`` stores it and returns its id) and analyse it.

        ``scheduler``: the Dask scheduler of the analyses of a refit (the epoch that
        fits a reference model analyses every stored epoch again).

        Raises
        ------
        NotFoundError
            No such network.
        ConflictError
            The network already has the epoch.
        ServiceError
            Bad data (:class:`~app.services.errors.InvalidDataError`,
            :class:`~app.services.errors.LibraryError`); nothing is kept.
        """
        with self.db.session() as s:
            net = self._row(s, network_id)
        dataset = add_dataset()
        try:
            return self._ingest(net, dataset, epoch_text, scheduler=scheduler)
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

        Until the network has its reference (the first epoch of model ``epoch``; the
        first epoch after the training window fits a model) the epochs go one by one.
        The rest are stored, then analysed as chunks of
        :func:`geodesy.reprocess.analyze_epochs`, as the tasks of the Dask ``scheduler``
        when one is given; the writes (states, alerts, series) then go in the order
        given, exactly as ingesting the epochs one by one would. ``progress`` is called
        with a count of steps done: two per epoch, its analysis and its write.
        """
        outcomes: list[EpochIngestOut | Exception | None] = [None] * len(add_datasets)
        tick = progress or (lambda count: None)
        k = 0
        while k < len(add_datasets) and self._reference_of(network_id) is None:
            outcomes[k] = _outcome(
                partial(self.ingest, network_id, add_datasets[k], epoch_text, scheduler=scheduler)
            )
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
            reference = self._reference_of(network_id)
            assert reference is not None  # set by the loop above
            version = self._model_version(network_id)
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
            # an epoch of the training window refits the model: the later analyses are
            # against the old one, and go one by one
            current = analysis if self._model_version(network_id) == version else None
            try:
                outcomes[int(analysis.key)] = self._ingest(
                    net, ds, epoch_text, current, scheduler=scheduler
                )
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
        *,
        scheduler: str | None = None,
    ) -> EpochIngestOut:
        if analysis is not None and analysis.result is not None:
            # read and checked by the analysis (read_stored_epoch): no second parse
            count, data_epoch = analysis.n_stations, analysis.epoch
            sset = None
        else:
            sset = self.store.stations(dataset, epoch_text)
            count, data_epoch = len(sset), sset.epoch
        if count > self.max_stations:
            raise TooManyStationsError(f"{count} stations, the limit is {self.max_stations}")
        epoch = _epoch_of(data_epoch, epoch_text, "epoch")
        for _ in range(STALE_RETRIES):
            try:
                return self._ingest_at(net, dataset, epoch_text, epoch, sset, analysis, scheduler)
            except _StaleError:  # a concurrent request changed the network first: again
                with self.db.session() as s:
                    net = self._row(s, net.id)
                analysis = None
        raise BusyError(f"network {net.name!r} changed {STALE_RETRIES} times during the request")

    def _ingest_at(
        self,
        net: Network,
        dataset: str,
        epoch_text: str | None,
        epoch: float,
        sset: StationSet | None,
        analysis: EpochAnalysis | None,
        scheduler: str | None,
    ) -> EpochIngestOut:
        """:meth:`_ingest` once, from what the network holds now (:class:`_StaleError` when a
        concurrent request changed what it was computed from)."""
        key = epoch_key(epoch)
        with self.db.session() as s:
            taken = s.get(NetworkEpoch, (net.id, key)) is not None
        if taken or (net.reference_epoch is not None and epoch_key(net.reference_epoch) == key):
            raise ConflictError(f"network {net.name!r} already has the epoch {epoch:.5f}")
        window = _window(net)
        if window is None and net.reference_dataset is None:  # the first epoch: the reference
            self._write(
                net,
                lambda s: self._set_reference(s, net.id, dataset, epoch, key),
                new_epoch=(key, epoch),
            )
            return EpochIngestOut(epoch=epoch, dataset=dataset, analysis=None, alerts=[])
        every = (net.reference or {}).get("refit_every_days")
        version = self._model_version(net.id) if window is not None else _ANY_MODEL
        fit_start = None if not isinstance(version, tuple) else version[0] / EPOCH_KEY_PER_YEAR
        if window is not None and (
            fit_start is None or window.contains(epoch) or (every is not None and epoch < fit_start)
        ):
            # a training epoch before the model is only stored; the first epoch after the
            # window fits the model, one inside it (or, with re-estimation, one before the
            # latest refit) refits: every epoch is analysed again
            row = NetworkEpoch(network_id=net.id, epoch_key=key, epoch=epoch, dataset_id=dataset)
            self._write(net, lambda s: s.add(row), new_epoch=(key, epoch))
            try:
                if epoch <= window.end and self._model_version(net.id) is None:
                    return EpochIngestOut(epoch=epoch, dataset=dataset, analysis=None, alerts=[])
                return self._refit(net, window, key, scheduler)
            except BaseException:
                self.db.write(lambda s: s.execute(_delete_epoch(net.id, key)))
                raise
        refitted, stored = None, None
        if fit_start is not None and refit_due(fit_start, epoch, every):
            with self.db.session() as s:
                stored = _epoch_count(s, net.id)
            refitted = self._reestimate_stored(net, epoch)
            analysis = None  # analysed against the model before
        if analysis is None:
            sset = sset if sset is not None else self.store.stations(dataset, epoch_text)
            result = self._analyze(net, sset, epoch, refitted)
        elif analysis.result is None:
            raise LibraryError(analysis.error_type or "", analysis.error or "")
        else:
            result = analysis.result
        training = window is not None and epoch <= window.end

        def write(s: Session) -> tuple[list[Alert], list[Alert]]:
            if refitted is not None:
                s.merge(
                    ReferenceModelRow(
                        network_id=net.id, fitted_key=key, model=refitted.as_dict(), created=now()
                    )
                )
            return self._record(s, net, key, epoch, dataset, result, training, new_row=True)

        alerts, redecided = self._write(
            net, write, new_epoch=(key, epoch), model=version, epochs=stored
        )
        self._notify(net, [*alerts, *redecided])
        return _ingest_out(epoch, dataset, result, alerts)

    def _record(
        self,
        s: Session,
        net: Network,
        key: int,
        epoch: float,
        dataset: str,
        result: DeformationResult,
        training: bool,
        *,
        new_row: bool,
    ) -> tuple[list[Alert], list[Alert]]:
        """Write an analysed epoch: its row (``new_row``, else update the stored one), the
        stations' rows, summaries and alerts. Returns the alerts of this epoch and those
        of later epochs decided again (a backfilled epoch changes what follows it).

        Each station's raw state is the library's (:func:`geodesy.monitoring.station_states`;
        ``"training"`` in the training window); its held state and the alerts come from
        :func:`geodesy.monitoring.hold_states` with the network's persistence.
        """
        states = station_states(result, _thresholds(net.thresholds))
        persistence = _persistence(net)
        parameters = _parameters_of(result)
        ids = [st.id for st in states]
        summaries = _summaries(s, net.id, ids)
        backfill = any(x.latest_key > key for x in summaries.values())
        if new_row:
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
        else:
            row = s.get(NetworkEpoch, (net.id, key))
            assert row is not None
            row.parameters, row.axes = parameters, result.axes
        origin = _series_origin(net, epoch)
        # the weighted sums of every station's velocity fit, all stations at once
        sums = _weighted_sums(
            epoch - origin,
            np.array([st.displacement_mm for st in states]).reshape(-1, 3),
            np.array([st.sigma_mm for st in states]).reshape(-1, 3),
        ).tolist()
        alerts: list[Alert] = []
        rows: list[dict[str, Any]] = []
        for st, add in zip(states, sums, strict=True):
            raw: State = "training" if training else st.state
            d, sd = st.displacement_mm, st.sigma_mm
            window = _window_of(summaries.get(st.id))
            if backfill:  # decided below, from the station's whole series
                held = Held(raw, window.level)
            else:
                history = window.raw
                held = hold_states(
                    [r for _, r in history] + [raw],
                    persistence,
                    initial=window.level,
                    context=len(history),
                )[0]
                if held.level != window.level:
                    starts = [e for e, _ in history] + [epoch]
                    start = starts[held.run_start] if held.run_start is not None else epoch
                    alerts.append(_new_alert(net, st.id, epoch, held.level, window.level, d, start))
            rows.append(
                {
                    "network_id": net.id,
                    "station": st.id,
                    "epoch_key": key,
                    "epoch": epoch,
                    "state": held.state,
                    "raw_state": raw,
                    "d1_mm": float(d[0]),
                    "d2_mm": float(d[1]),
                    "d3_mm": float(d[2]),
                    "s1_mm": float(sd[0]),
                    "s2_mm": float(sd[1]),
                    "s3_mm": float(sd[2]),
                    "p_value": st.p_value,
                }
            )
            x = _accumulate(summaries, net, st.id, key, held.state, epoch - origin, add)
            if not backfill:
                x.window = window.after(epoch, raw, held.level, persistence).as_json()
        # executemanys outside the unit of work (50 ORM objects cost more to track than to
        # write); a later query of this transaction sees them like flushed objects
        s.execute(insert(StationEpoch), rows)
        _store_summaries(s, summaries.values())
        s.add_all(alerts)
        if not backfill:
            return alerts, []
        s.flush()
        redecided: list[Alert] = []
        for station in ids:
            now_, later = _redecide(s, net, station, key, persistence)
            alerts += now_
            redecided += later
        return alerts, redecided

    def _refit(
        self, net: Network, window: TrainingWindow, trigger: int, scheduler: str | None
    ) -> EpochIngestOut:
        """Fit the network's reference model on the epochs of its training window and
        analyse every stored epoch against it again (states, alerts and series anew);
        with re-estimation, the model is fitted again at each start of
        :func:`geodesy.monitoring.refit_starts` on the epochs before it, without their
        alarms, and the epochs from there on are analysed against that. Returns what the
        epoch ``trigger`` gave. Computed again when a concurrent request adds an epoch or
        fits the model meanwhile."""
        for _ in range(STALE_RETRIES):
            try:
                return self._refit_once(net, window, trigger, scheduler)
            except _StaleError:
                continue
        raise BusyError(f"network {net.name!r} changed {STALE_RETRIES} times during the refit")

    def _refit_once(
        self, net: Network, window: TrainingWindow, trigger: int, scheduler: str | None
    ) -> EpochIngestOut:
        spec = cast(dict[str, Any], net.reference)
        with self.db.session() as s:
            rows = s.scalars(
                select(NetworkEpoch)
                .where(NetworkEpoch.network_id == net.id)
                .order_by(NetworkEpoch.epoch_key)
            ).all()
            version = _version(s, net.id)
        read: dict[str, tuple[DatasetFiles, float]] = {
            r.dataset_id: (self.store.files(r.dataset_id), r.epoch) for r in rows
        }
        try:
            done = reanalyze(
                [r.dataset_id for r in rows],
                [r.epoch for r in rows],
                partial(read_network_epoch, read, self.max_stations),
                window=window,
                model=spec["model"],
                noise=spec["noise"],
                refit_every_days=spec.get("refit_every_days"),
                thresholds=_thresholds(net.thresholds),
                persistence=_persistence(net),
                options=AnalysisOptions.from_mapping(net.options),
                scheduler=scheduler,
            )
        except GeodesyError as err:
            raise LibraryError.of(err) from None
        model, fitted_key = done.model, rows[done.fitted_index].epoch_key
        analyses = done.analyses
        by_dataset = {a.key: a for a in analyses}
        trigger_row = next(r for r in rows if r.epoch_key == trigger)
        mine = by_dataset[trigger_row.dataset_id]
        if mine.result is None:
            raise LibraryError(mine.error_type or "", mine.error or "")

        def write(s: Session) -> tuple[list[Alert], list[Alert]]:
            for table in (StationEpoch, Alert, StationSummary):
                s.execute(sa_delete(table).where(table.network_id == net.id))
            fit = ReferenceModelRow(
                network_id=net.id, fitted_key=fitted_key, model=model.as_dict(), created=now()
            )
            s.merge(fit)  # a new version: every process's cached model is out of date
            out: tuple[list[Alert], list[Alert]] = ([], [])
            later: list[Alert] = []
            for r in rows:
                result = by_dataset[r.dataset_id].result
                if result is None:  # analysed before, not now: kept, without states
                    r.parameters = None
                    s.merge(r)
                    continue
                got = self._record(
                    s, net, r.epoch_key, r.epoch, r.dataset_id, result,
                    r.epoch <= window.end, new_row=False,
                )  # fmt: skip
                if r.epoch_key == trigger:
                    out = got
                else:
                    later += got[0]
            return out[0], later

        alerts, later = self._write(net, write, model=version, epochs=len(rows))
        self._models.pop(net.id, None)
        self._notify(net, [*alerts, *later])
        return _ingest_out(trigger_row.epoch, trigger_row.dataset_id, mine.result, alerts)

    def _reestimate_stored(self, net: Network, epoch: float) -> ReferenceModel:
        """The model fitted again at ``epoch`` on the stored epochs before it, without the
        stations whose stored (held) state there is alarm."""
        with self.db.session() as s:
            rows = s.scalars(
                select(NetworkEpoch)
                .where(NetworkEpoch.network_id == net.id, NetworkEpoch.epoch < epoch)
                .order_by(NetworkEpoch.epoch_key)
            ).all()
            held = s.execute(
                select(StationEpoch.epoch_key, StationEpoch.station).where(
                    StationEpoch.network_id == net.id, StationEpoch.state == "alarm"
                )
            ).all()
        alarmed: dict[int, set[str]] = {}
        for k, station in held:
            alarmed.setdefault(k, set()).add(station)
        read = {r.dataset_id: (self.store.files(r.dataset_id), r.epoch) for r in rows}
        spec = cast(dict[str, Any], net.reference)
        try:
            data = [read_network_epoch(read, self.max_stations, r.dataset_id) for r in rows]
            return refit_model(
                data,
                [alarmed.get(r.epoch_key, set()) for r in rows],
                spec["model"],
                noise=spec["noise"],
            )
        except GeodesyError as err:
            raise LibraryError.of(err) from None

    def _write(
        self,
        net: Network,
        work: Callable[[Session], T],
        *,
        new_epoch: tuple[int, float] | None = None,
        model: object = _ANY_MODEL,
        epochs: int | None = None,
    ) -> T:
        """Run ``work`` in one transaction that holds the network's row lock, so that the
        writes of one network go one at a time, each reading what the one before it
        committed (PostgreSQL: ``SELECT ... FOR UPDATE``; SQLite has one writer at a time).
        The states, summaries and alerts are a read-modify-write of the station's
        history: without the lock two concurrent ingests lose each other's updates.

        ``new_epoch`` (key, epoch): a ConflictError when the network has it already (a concurrent
        request stored it first). ``model``: the model version the work was computed
        against; ``epochs``: how many epochs the network had then. When either changed,
        :class:`_StaleError`: the caller computes again.
        """

        def locked(s: Session) -> T:
            s.execute(select(Network.id).where(Network.id == net.id).with_for_update())
            if new_epoch is not None and s.get(NetworkEpoch, (net.id, new_epoch[0])) is not None:
                raise ConflictError(
                    f"network {net.name!r} already has the epoch {new_epoch[1]:.5f}",
                )
            if model is not _ANY_MODEL and _version(s, net.id) != model:
                raise _StaleError("the network's model was fitted again meanwhile")
            if epochs is not None and _epoch_count(s, net.id) != epochs:
                raise _StaleError("epochs were added meanwhile")
            return work(s)

        try:
            return self.db.write(locked)
        except IntegrityError as err:  # a constraint the checks above did not foresee
            raise ConflictError(
                f"network {net.name!r} was changed by a concurrent request"
            ) from err

    def _notify(self, net: Network, alerts: Sequence[Alert]) -> None:
        if net.webhook_url and alerts:
            self.notify({"network": net.id, "alerts": [a.id for a in alerts]})

    def _set_reference(self, s: Session, network_id: str, dataset: str, epoch: float, key: int):
        net = s.get(Network, network_id)
        if net is None or net.reference_dataset is not None:  # another request was first
            raise _StaleError("the network's reference epoch was just set")
        net.reference_dataset, net.reference_epoch = dataset, epoch
        s.add(NetworkEpoch(network_id=network_id, epoch_key=key, epoch=epoch, dataset_id=dataset))

    def _model_version(self, network_id: str) -> tuple[int, float] | None:
        """Which fit of the network's model is stored (None: no model)."""
        with self.db.session() as s:
            return _version(s, network_id)

    def _model(self, network_id: str) -> ReferenceModel | None:
        """The network's fitted reference model (kept in memory per fit)."""
        version = self._model_version(network_id)
        if version is None:
            return None
        cached = self._models.get(network_id)
        if cached is not None and cached[0] == version:
            return cached[1]
        with self.db.session() as s:
            row = s.get(ReferenceModelRow, network_id)
            assert row is not None
            model = ReferenceModel.from_dict(row.model)
        self._models[network_id] = (version, model)
        return model

    def _reference_of(self, network_id: str) -> StationSet | ExpectedPositions | None:
        """What the network's next epoch is analysed against: its reference epoch, its
        fitted model, its solution's velocities, or None when there is none yet."""
        with self.db.session() as s:
            net = self._row(s, network_id)
        return self._expected(net)

    def _expected(self, net: Network) -> StationSet | ExpectedPositions | None:
        if net.reference is None:
            return None if net.reference_dataset is None else self._reference(net)
        if net.reference["model"] == "velocities":
            return self._solution(net.reference["dataset"])
        return self._model(net.id)

    def _solution(self, dataset: str) -> SolutionReference | VelocityTable:
        """The velocities model of a dataset: a SINEX with every site's velocities or a
        station velocity CSV (kept in memory: files do not change)."""
        cached = self._solutions.get(dataset)
        if cached is None:
            files = self.store.files(dataset)
            if files.format not in ("sinex", "csv"):
                raise InvalidReferenceError(
                    f"the velocities model needs a SINEX or a station velocity CSV, "
                    f"{files.name!r} is {files.format}",
                    field="reference.dataset",
                )
            path = files.folder / files.files[0]
            try:
                if files.format == "sinex":
                    solution = replace(read_sinex(path), path=files.original_names[0])
                    cached = SolutionReference(solution)
                else:
                    cached = VelocityTable.read(str(path))
            except GeodesyError as err:
                detail = uploaded_names(
                    str(err), files.folder, list(files.files), list(files.original_names)
                )
                raise LibraryError(type(err).__name__, detail) from None
            self._solutions[dataset] = cached
        return cached

    def _reference(self, net: Network) -> StationSet:
        """The stations of the network's reference epoch (kept in memory: a dataset's
        files do not change; reading them again cost 12 ms of every 50-station ingest)."""
        row = self.store.get_row(net.reference_dataset or "")
        ref_epoch = str(net.reference_epoch) if is_time_series(row.format) else None
        key = (row.id, ref_epoch)
        if key not in self._references:
            self._references[key] = self.store.stations(row.id, ref_epoch)
        return self._references[key]

    def _analyze(
        self, net: Network, sset: StationSet, epoch: float, model: ReferenceModel | None = None
    ) -> DeformationResult:
        """The analysis of an epoch against the network's reference (or ``model``)."""
        expected = model or self._expected(net)
        assert expected is not None  # the caller set the reference first
        try:
            reference = expected if isinstance(expected, StationSet) else expected.at([epoch])[0]
            pair = pair_epochs(reference, sset)
            return pair.analyze(AnalysisOptions.from_mapping(net.options))
        except GeodesyError as err:
            raise LibraryError.of(err) from None

    def import_series(
        self,
        network_id: str,
        files: Sequence[tuple[str, Path]],
        fmt: str | None = None,
        *,
        positions: StationSet | None = None,
        align: AlignRule = "day",
        scheduler: str | None = None,
        expect: Callable[[int], object] | None = None,
        progress: Callable[[int], object] | None = None,
    ) -> SeriesImportOut:
        """Station series files (one station each, any format of
        :func:`geodesy.timeseries.read_series`) into the network, as one backfill.

        The records are cut into network epochs (:func:`geodesy.monitoring.align_series`,
        rule ``align``) and ingested by :meth:`ingest_many` in time order (a network
        without its reference epoch takes the first epoch with the most stations as
        it, and that one goes first). A file that
        cannot be read or placed is reported and nothing of it goes in; the others go in.
        Displacement-only files take their stations' positions from ``positions``, else
        from the network's reference epoch. ``expect(total)`` is called once with the
        count of progress steps, ``progress`` as :meth:`ingest_many` calls it.
        """
        with self.db.session() as s:
            net = self._row(s, network_id)
        series: list[TimeSeries] = []
        errors: dict[str, str] = {}
        for name, path in files:
            try:
                series.append(replace(read_series(path, fmt), source=name))
            except (GeodesyError, OSError) as err:
                errors[name] = str(err).replace(str(path), name)
        if positions is None and net.reference_dataset is not None:
            positions = self._reference(net)
        aligned = align_series(series, positions=positions, rule=align)
        errors.update(aligned.failed)
        epochs = list(aligned.epochs)
        if net.reference is None and net.reference_dataset is None and epochs:
            # the first epoch ingested becomes the reference: the first with the most
            # stations (a series that starts alone would leave the others unmatched)
            first = max(range(len(epochs)), key=lambda k: (len(epochs[k]), -k))
            epochs.insert(0, epochs.pop(first))
        if expect is not None:
            expect(2 * len(epochs))
        adds = [
            partial(_add_epoch, self.store, sset, f"{net.name}: {sset.source}", net.id)
            for sset in epochs
        ]
        outcomes = self.ingest_many(network_id, adds, None, scheduler=scheduler, progress=progress)
        done = [o for o in outcomes if isinstance(o, EpochIngestOut)]
        skipped = [o for o in outcomes if isinstance(o, ConflictError)]
        failed = [
            f"{sset.source}: {getattr(o, 'detail', o)}"
            for sset, o in zip(epochs, outcomes, strict=True)
            if isinstance(o, Exception) and not (isinstance(o, ConflictError))
        ]
        by_name = {s.source: s for s in series}
        return SeriesImportOut(
            align=align,
            files=[
                SeriesFileOut(name=name, error=errors[name])
                if name in errors
                else SeriesFileOut(
                    name=name,
                    station=by_name[name].station,
                    records=aligned.stations.get(by_name[name].station, 0),
                )
                for name, _ in files
            ],
            epochs=len(epochs),
            ingested=len(done),
            skipped=len(skipped),
            failed=failed,
            alerts=sum(len(o.alerts) for o in done),
        )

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
                displacement_enu_mm=_d(last) if here else [None, None, None],
                sigma_enu_mm=_s(last) if here else [None, None, None],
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
                c.epoch, c.d1_mm, c.d2_mm, c.d3_mm, c.s1_mm, c.s2_mm, c.s3_mm, c.state, c.raw_state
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


def _outcome(ingest: Callable[[], EpochIngestOut]) -> EpochIngestOut | Exception:
    """What ``ingest()`` returns, or the error it raised."""
    try:
        return ingest()
    except Exception as err:
        return err


def _add_epoch(store: DatasetStore, sset: StationSet, name: str, network_id: str) -> str:
    return store.add_stations(sset, name=name, network_id=network_id).id


def read_network_epoch(
    epochs: dict[str, tuple[DatasetFiles, float]], max_stations: int, key: str
) -> StationSet:
    """The stored epoch ``key`` of ``epochs`` (dataset files, the epoch it was ingested at),
    as a refit reads it (picklable with partial, for Dask): a time series at that epoch,
    and the epoch set where the file gives none."""
    files, epoch = epochs[key]
    text = str(epoch) if is_time_series(files.format) else None
    sset = read_stored_epoch({key: (files, text)}, max_stations, key)
    return sset if sset.epoch is not None else replace(sset, epochs=np.full(len(sset), epoch))


def _persistence(net: Network) -> Persistence:
    """The network's persistence (1 of 1 for a network made before there was one)."""
    return Persistence(**net.persistence) if net.persistence else Persistence()


def _window(net: Network) -> TrainingWindow | None:
    """The training window of a mean or trajectory model (None: models epoch, velocities)."""
    if net.reference is None or "training" not in net.reference:
        return None
    return TrainingWindow(net.reference["training"]["start"], net.reference["training"]["end"])


def _reference_out(s: Session, net: Network) -> ReferenceOut:
    spec = net.reference
    if spec is None:
        return ReferenceOut(model="epoch")
    if spec["model"] == "velocities":
        return ReferenceOut(model="velocities", dataset=spec["dataset"])
    fitted = s.scalar(
        select(ReferenceModelRow.fitted_key).where(ReferenceModelRow.network_id == net.id)
    )
    return ReferenceOut(
        model=spec["model"],
        training_start=spec["training"]["start"],
        training_end=spec["training"]["end"],
        noise=spec["noise"],
        refit_every_days=spec.get("refit_every_days"),
        fitted_epoch=None if fitted is None else fitted / EPOCH_KEY_PER_YEAR,
    )


def _series_origin(net: Network, epoch: float) -> float:
    """The time origin of a network's velocity sums (yr): near the data."""
    if net.reference_epoch is not None:
        return net.reference_epoch
    window = _window(net)
    return epoch if window is None else window.start


def _parameters_of(result: DeformationResult) -> dict[str, Any]:
    """What an epoch's row keeps of its analysis (the similarity, the stable points)."""
    sim = result.similarity
    return {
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


def _ingest_out(
    epoch: float, dataset: str, result: DeformationResult, alerts: Sequence[Alert]
) -> EpochIngestOut:
    parameters = _parameters_of(result)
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


def _version(s: Session, network_id: str) -> tuple[int, float] | None:
    row = s.execute(
        select(ReferenceModelRow.fitted_key, ReferenceModelRow.created).where(
            ReferenceModelRow.network_id == network_id
        )
    ).first()
    return None if row is None else (row[0], _utc(row[1]).timestamp())


def _epoch_count(s: Session, network_id: str) -> int:
    return int(
        s.scalar(select(func.count()).select_from(NetworkEpoch).where(
            NetworkEpoch.network_id == network_id
        )) or 0
    )  # fmt: skip


def _delete_epoch(network_id: str, key: int) -> Any:
    return sa_delete(NetworkEpoch).where(
        NetworkEpoch.network_id == network_id, NetworkEpoch.epoch_key == key
    )


def _new_alert(
    net: Network,
    station: str,
    at: float,
    state: str,
    before: str,
    d_mm: Sequence[float] | FloatArray,
    run_start: float,
) -> Alert:
    return Alert(
        id=uuid.uuid4().hex,
        network_id=net.id,
        station=station,
        epoch=at,
        state=state,
        previous_state=before,
        run_start_epoch=run_start,
        displacement_mm=[float(v) for v in d_mm],
        created=now(),
        delivery="pending" if net.webhook_url else "none",
        delivery_attempts=0,
    )


@dataclass(frozen=True)
class _Window:
    """A station's held level and the raw states of its last epochs with a level (the
    ``m - 1`` the next epoch's window needs), as its summary keeps them."""

    level: State
    raw: tuple[tuple[float, State], ...] = ()

    @classmethod
    def of(
        cls, level: State, levelled: Sequence[tuple[float, State]], persistence: Persistence
    ) -> _Window:
        """The window after epochs whose raw levels are ``levelled``: the last m - 1."""
        keep = persistence.of - 1
        return cls(level, tuple(levelled[-keep:]) if keep else ())

    def after(self, epoch: float, raw: State, level: State, persistence: Persistence) -> _Window:
        entries = (*self.raw, (epoch, raw)) if raw in SEVERITY else self.raw
        return _Window.of(level, entries, persistence)

    def as_json(self) -> dict[str, Any]:
        return {"level": self.level, "raw": [[e, r] for e, r in self.raw]}


def _window_of(x: StationSummary | _Summary | None) -> _Window:
    if x is None:
        return _Window("ok")
    if x.window:
        return _Window(x.window["level"], tuple((e, r) for e, r in x.window["raw"]))
    # a summary from before persistence (decided 1 of 1): its latest state
    return _Window(x.latest_state if x.latest_state in SEVERITY else "ok")


def _redecide(
    s: Session, net: Network, station: str, key: int, persistence: Persistence
) -> tuple[list[Alert], list[Alert]]:
    """A station's held states and alerts from the epoch ``key`` on, decided again from its
    whole series (after a backfill): the alerts at ``key``, and those after it."""
    rows = s.scalars(
        select(StationEpoch)
        .where(StationEpoch.network_id == net.id, StationEpoch.station == station)
        .order_by(StationEpoch.epoch_key)
    ).all()
    raw = [cast(State, r.raw_state or r.state) for r in rows]
    held = hold_states(raw, persistence)
    at = next(r.epoch for r in rows if r.epoch_key == key)
    s.execute(
        sa_delete(Alert).where(
            Alert.network_id == net.id, Alert.station == station, Alert.epoch >= at
        )
    )
    here: list[Alert] = []
    later: list[Alert] = []
    level: State = "ok"
    for r, h in zip(rows, held, strict=True):
        if r.epoch_key >= key and h.level != level:
            start = r.epoch if h.run_start is None else rows[h.run_start].epoch
            alert = _new_alert(net, station, r.epoch, h.level, level, _d(r), start)
            (here if r.epoch_key == key else later).append(alert)
        r.state = h.state
        level = h.level
    s.add_all([*here, *later])
    summary = s.get(StationSummary, (net.id, station))
    if summary is not None:
        levelled = [(r.epoch, x) for r, x in zip(rows, raw, strict=True) if x in SEVERITY]
        summary.window = _Window.of(level, levelled, persistence).as_json()
        summary.latest_state = held[-1].state
    return here, later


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
        raise InvalidRequestError(
            f"{label}: the file gives no epoch; send the form field or JSON member 'epoch'",
            field="epoch",
        )
    return epoch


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


def _weighted_sums(t: float, d: np.ndarray, sd: np.ndarray) -> np.ndarray:
    """What an epoch ``t`` (yr from the reference) adds to the stations' velocity-fit sums
    (n, 18): ``w, w t, w t^2, w d, w d t, w d^2`` per component, ``d`` and ``sd`` (n, 3) in
    mm, ``w = 1 / sd^2`` (no weight for a sigma of 0)."""
    w = np.where(sd > 0, 1.0 / np.where(sd > 0, sd, 1.0) ** 2, 0.0)
    return np.concatenate([w, w * t, w * t * t, w * d, w * d * t, w * d * d], axis=1)


@dataclass
class _Summary:
    """A :class:`StationSummary` row as an ingest reads and writes it: plain values, written
    back by :func:`_store_summaries` (``new``: an insert, else an update)."""

    network_id: str
    station: str
    latest_key: int
    latest_state: str
    count: int
    t_min: float
    t_max: float
    sums: list[float]
    window: dict[str, Any] | None
    new: bool = False


_SUMMARY_COLUMNS = tuple(c.name for c in StationSummary.__table__.columns)


def _summaries(s: Session, network_id: str, stations: Sequence[str]) -> dict[str, _Summary]:
    """The summaries of ``stations`` (those that have one), by station, as plain values."""
    columns = [getattr(StationSummary, c) for c in _SUMMARY_COLUMNS]
    query = select(*columns).where(
        StationSummary.network_id == network_id, StationSummary.station.in_(stations)
    )
    return {row.station: _Summary(**row._mapping) for row in s.execute(query)}


def _store_summaries(s: Session, summaries: Iterable[_Summary]) -> None:
    """Write ``summaries`` back: one executemany of the new ones, one of the others (by
    primary key)."""
    rows: dict[bool, list[dict[str, Any]]] = {True: [], False: []}
    for x in summaries:
        rows[x.new].append({c: getattr(x, c) for c in _SUMMARY_COLUMNS})
    if rows[True]:
        s.execute(insert(StationSummary), rows[True])
    if rows[False]:
        s.execute(update(StationSummary), rows[False])
    # a summary the session holds as an object (a re-decision earlier in this transaction)
    # is read again from the rows
    for obj in list(s.identity_map.values()):
        if isinstance(obj, StationSummary):
            s.expire(obj)


def _accumulate(
    summaries: dict[str, _Summary],
    net: Network,
    station: str,
    key: int,
    state: str,
    t: float,
    add: list[float],
) -> _Summary:
    """Add one epoch (``t`` yr from the reference, its :func:`_weighted_sums` ``add``, the
    station's ``state`` there) to a station's summary, and return the summary."""
    x = summaries.get(station)
    if x is None:
        x = _Summary(net.id, station, key, state, 0, t, t, [0.0] * 18, None, new=True)
        summaries[station] = x
    x.sums = [a + b for a, b in zip(x.sums, add, strict=True)]
    x.count += 1
    x.t_min, x.t_max = min(x.t_min, t), max(x.t_max, t)
    if key >= x.latest_key:
        x.latest_key, x.latest_state = key, state
    return x


def _d(r: StationEpoch) -> list[float]:
    return [r.d1_mm, r.d2_mm, r.d3_mm]


def _s(r: StationEpoch) -> list[float]:
    return [r.s1_mm, r.s2_mm, r.s3_mm]


def alert_out(a: Alert) -> AlertOut:
    return AlertOut(
        station=a.station,
        epoch=a.epoch,
        run_start_epoch=a.run_start_epoch,
        state=a.state,
        previous_state=a.previous_state,
        displacement_enu_mm=list(a.displacement_mm),
        created=_utc(a.created).isoformat(),
        delivery=a.delivery,
        delivery_attempts=a.delivery_attempts,
    )
