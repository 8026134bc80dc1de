"""Importing per-station series into a network: aligned into epochs, then ingested."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace
from functools import partial
from pathlib import Path

from app.schemas import EpochIngestOut, SeriesFileOut, SeriesImportOut
from app.services.errors import ConflictError
from app.services.networks.ingest import Ingestion
from app.services.networks.rows import _add_epoch
from geodesy.exceptions import GeodesyError
from geodesy.monitoring import AlignRule, align_series
from geodesy.stations import StationSet
from geodesy.timeseries import TimeSeries, read_series


class SeriesImports(Ingestion):
    """Series files in, network epochs out (:func:`geodesy.monitoring.align_series`)."""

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
