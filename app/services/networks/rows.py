"""The stored rows of a network: keys, conversions to the library's values and to schemas."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from sqlalchemy import delete as sa_delete
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.db import Alert, Network, NetworkEpoch, ReferenceModelRow, StationEpoch, StationSummary
from app.schemas import AlertOut, EpochIngestOut, EpochSummary, GlobalTestOut, ReferenceOut
from app.services.datasets import (
    DatasetFiles,
    DatasetStore,
    _utc,
    is_time_series,
    read_stored_epoch,
)
from app.services.errors import InvalidRequestError
from geodesy._typing import FloatArray
from geodesy.deformation import DeformationResult
from geodesy.epochs import parse_epoch
from geodesy.monitoring import Persistence, Thresholds, TrainingWindow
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


def _vector(v: Sequence[float | None] | None) -> FloatArray | None:
    """A (3,) array, or None for a missing vector (no data at the latest epoch)."""
    if v is None or any(x is None for x in v):
        return None
    return np.array(v, dtype=float)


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


def _displacement_mm(r: StationEpoch) -> list[float]:
    """The row's displacement (mm) in the network's axes: E, N, U or x, y, z (``axes``)."""
    return [r.displacement_1_mm, r.displacement_2_mm, r.displacement_3_mm]


def _sigma_mm(r: StationEpoch) -> list[float]:
    """Its standard deviations (mm), the same axes."""
    return [r.sigma_1_mm, r.sigma_2_mm, r.sigma_3_mm]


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
