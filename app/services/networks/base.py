"""The network service's state and the reference every analysis uses."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any, TypeVar

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.db import Alert, Database, Network, NetworkEpoch, ReferenceModelRow
from app.schemas import NetworkOut, PersistenceIn
from app.services.datasets import DatasetStore, _utc, is_time_series, uploaded_names
from app.services.errors import ConflictError, InvalidReferenceError, LibraryError, NotFoundError
from app.services.networks.rows import (
    _epoch_count,
    _persistence,
    _reference_has_row,
    _reference_out,
    _version,
)
from app.services.webhooks import IPNetwork
from geodesy.exceptions import GeodesyError
from geodesy.io import read_sinex
from geodesy.monitoring import ExpectedPositions, ReferenceModel, SolutionReference, VelocityTable
from geodesy.stations import StationSet

T = TypeVar("T")
_ANY_MODEL = object()
"""For :meth:`NetworkBase._write`: no model check."""
STALE_RETRIES = 5
"""Times an ingest is computed again when a concurrent one changed the network first."""


class _StaleError(Exception):
    """What a write was computed from changed before it got the network's lock."""


class NetworkBase:
    """The state of the network service (database, store, caches) and what both the ingest
    and the queries read: a network's row, its reference and model."""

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

    def _row(self, s: Session, network_id: str) -> Network:
        net = s.get(Network, network_id) if len(network_id) <= 32 else None
        if net is None:
            raise NotFoundError(f"no network {network_id!r}")
        return net

    def _out(self, s: Session, net: Network) -> NetworkOut:
        count = _epoch_count(s, net.id)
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
            epochs=count + (0 if _reference_has_row(s, net) else 1),
            created=_utc(net.created).isoformat(),
        )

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

    def _notify(self, net: Network, alerts: Sequence[Alert]) -> None:
        if net.webhook_url and alerts:
            self.notify({"network": net.id, "alerts": [a.id for a in alerts]})

    def get(self, network_id: str) -> NetworkOut:
        with self.db.session() as s:
            return self._out(s, self._row(s, network_id))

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
