"""Arrays <-> schemas."""

from __future__ import annotations

import numpy as np

from app.schemas import EpochIn, SimilarityResponse
from app.services.errors import InvalidDataError, TooManyStationsError
from geodesy.covariance import blocks_of, cov_from_sigma_corr
from geodesy.deformation import DeformationResult
from geodesy.epochs import parse_epoch
from geodesy.report.serialize import deformation_fields
from geodesy.stations import StationSet


def epoch_to_stations(epoch: EpochIn, label: str, max_stations: int) -> StationSet:
    """A StationSet from an inline epoch; InvalidDataError naming the station for duplicates
    or bad values."""
    if len(epoch.stations) > max_stations:
        raise TooManyStationsError(
            f"{label}: {len(epoch.stations)} stations, the limit is {max_stations}",
        )
    ids = [s.id for s in epoch.stations]
    seen: set[str] = set()
    for sid in ids:
        if sid in seen:
            raise InvalidDataError(f"{label}: duplicate station id {sid!r}", station=sid)
        seen.add(sid)
    xyz = np.array([s.xyz for s in epoch.stations], dtype=float)
    full = None if epoch.full_cov is None else _full_covariance(epoch.full_cov, len(ids), label)
    cov = _station_covariances(epoch, label) if full is None else blocks_of(full)
    bad = ~np.isfinite(xyz).all(axis=1) | ~np.isfinite(cov).all(axis=(1, 2))
    if bad.any():
        sid = ids[int(np.argmax(bad))]
        raise InvalidDataError(f"{label}: station {sid!r} holds NaN or inf", station=sid)
    try:
        t = parse_epoch(epoch.epoch) if epoch.epoch is not None else np.nan
    except ValueError as err:
        raise InvalidDataError(f"{label}.epoch: {err}", field="epoch") from None
    return StationSet(
        tuple(ids), xyz, cov, np.full(len(ids), t), full, frame=epoch.frame, source=label
    )


def _station_covariances(epoch: EpochIn, label: str) -> np.ndarray:
    """(n, 3, 3) from each station's cov, or sigma and corr."""
    cov = np.empty((len(epoch.stations), 3, 3))
    for k, s in enumerate(epoch.stations):
        if s.cov is not None:
            cov[k] = s.cov
        else:
            sig, corr = np.array([s.sigma]), np.array([s.corr])
            if not (np.all(sig > 0) and np.all(np.abs(corr) <= 1)):
                raise InvalidDataError(
                    f"{label}: station {s.id!r} needs sigma > 0 and |corr| <= 1",
                    station=s.id,
                )
            cov[k] = cov_from_sigma_corr(sig, corr)[0]
    return cov


def _full_covariance(rows: list[list[float]], n: int, label: str) -> np.ndarray:
    """The inline (3n, 3n) matrix; InvalidDataError for a ragged or mis-sized one (the
    estimators check symmetry and definiteness, naming the station)."""
    if len(rows) != 3 * n or any(len(r) != 3 * n for r in rows):
        raise InvalidDataError(
            f"{label}.full_cov: expected {3 * n} rows of {3 * n} numbers for {n} stations",
            field="full_cov",
        )
    return np.array(rows, dtype=float)


def response(
    result: DeformationResult, source_xyz: np.ndarray, notes: list[str]
) -> SimilarityResponse:
    """The response body of a similarity/analysis: the library's fields (what
    ``geodesy analyze --json`` prints) and what reading and pairing noted."""
    return SimilarityResponse.model_validate(
        {**deformation_fields(result, source_xyz), "notes": notes}
    )
