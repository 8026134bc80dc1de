"""Fitting a network's reference model again, and re-analysing the stored epochs."""

from __future__ import annotations

from functools import partial
from typing import Any, cast

from sqlalchemy import delete as sa_delete
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.db import (
    Alert,
    Network,
    NetworkEpoch,
    ReferenceModelRow,
    StationEpoch,
    StationSummary,
    now,
)
from app.schemas import EpochIngestOut
from app.services.datasets import DatasetFiles
from app.services.errors import BusyError, LibraryError
from app.services.networks.base import STALE_RETRIES, _StaleError
from app.services.networks.record import Recording
from app.services.networks.rows import (
    _ingest_out,
    _persistence,
    _thresholds,
    _version,
    read_network_epoch,
)
from geodesy.exceptions import GeodesyError
from geodesy.monitoring import ReferenceModel, TrainingWindow, reanalyze, refit_model
from geodesy.options import AnalysisOptions


class Refits(Recording):
    """A reference model fitted (again) on the stored epochs, which are all analysed anew."""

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
