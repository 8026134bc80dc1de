"""Ingesting epochs into a network."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import partial

from sqlalchemy.orm import Session

from app.db import Alert, Network, NetworkEpoch, ReferenceModelRow, now
from app.schemas import EpochIngestOut
from app.services.datasets import read_stored_epoch
from app.services.errors import BusyError, ConflictError, LibraryError, TooManyStationsError
from app.services.networks.base import _ANY_MODEL, STALE_RETRIES, _StaleError
from app.services.networks.refit import Refits
from app.services.networks.rows import (
    EPOCH_KEY_PER_YEAR,
    _delete_epoch,
    _epoch_count,
    _epoch_of,
    _ingest_out,
    _outcome,
    _window,
    epoch_key,
)
from geodesy.deformation import DeformationResult
from geodesy.exceptions import GeodesyError
from geodesy.monitoring import ReferenceModel, refit_due
from geodesy.options import AnalysisOptions
from geodesy.pairing import pair_epochs
from geodesy.reprocess import EpochAnalysis, analyze_epochs
from geodesy.stations import StationSet


class Ingestion(Refits):
    """Epochs in: analysed against the reference, states held, alerts raised, written in
    one transaction; model fits and refits; series imports."""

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
