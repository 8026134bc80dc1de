"""Analyses, batches and series fits: run at once or as background jobs with progress, stored in
the database."""

from __future__ import annotations

import io
import logging
import time
import uuid
from functools import partial
from typing import Any, cast

import numpy as np
from sqlalchemy import select, update
from sqlalchemy.orm import Session

from app.config import Settings
from app.db import Alert, Analysis, Database, Job, Network
from app.errors import problem_of
from app.schemas import (
    AnalysisOut,
    AnalysisRequest,
    BatchOut,
    BatchRequest,
    BatchRow,
    DatasetRef,
    JobOut,
    JobState,
    SeriesFitOut,
    SeriesFitResult,
    SimilarityResponse,
)
from app.services.datasets import (
    NOT_GEOCENTRIC,
    DatasetFiles,
    DatasetStore,
    read_stored_epoch,
)
from app.services.errors import (
    NotFoundError,
    NotGeocentricError,
    QueueFullError,
    ServiceError,
    TooManyStationsError,
)
from app.services.networks import alert_out
from app.services.queue import JobFailedError, JobQueue, Progress, Workers
from app.services.series import SeriesFitRequest, fit_series
from app.services.similarity import compute
from app.services.webhooks import deliver
from geodesy.budget import time_budget
from geodesy.exceptions import GeodesyError, TimeBudgetError
from geodesy.frames import ecef2enu_matrix, ecef2geodetic
from geodesy.options import AnalysisOptions, EstimationOptions
from geodesy.reprocess import EpochEstimate, reprocess, write_estimates_csv
from geodesy.similarity import PARAMETER_NAMES
from geodesy.stations import StationSet

log = logging.getLogger("geodesy.jobs")
RESULT_ROUTES = {"analysis": "analyses", "batch": "batches", "series": "series/fits"}
"""Where the result of each kind of job is read (under /v1)."""


class JobRunner:
    """Analyses and batches, run at once or queued as durable jobs (:mod:`app.services.queue`)."""

    def __init__(self, db: Database, settings: Settings, store: DatasetStore) -> None:
        self.db, self.settings, self.store = db, settings, store
        self.queue = JobQueue(
            db, lease_s=settings.job_lease_s, max_attempts=settings.job_max_attempts
        )
        self.workers = Workers(
            self.queue,
            {"analysis": self._run_analysis, "batch": self._run_batch, "series": self._run_series},
            threads=settings.max_concurrent_jobs,
            poll_s=settings.job_poll_s,
        )
        # deliveries have threads of their own: slow receivers never hold a user's job
        self.deliveries = Workers(
            self.queue,
            {"webhook": self._run_webhook},
            threads=settings.webhook_threads,
            poll_s=settings.job_poll_s,
        )

    def start(self) -> None:
        self.workers.start()
        self.deliveries.start()

    def shutdown(self) -> None:
        self.workers.stop()
        self.deliveries.stop(timeout_s=5.0)  # a delivery cut short is retried from the queue

    # --- jobs ---------------------------------------------------------------------------

    def submit(self, kind: str, payload: dict[str, Any]) -> JobOut:
        if self.db.active_jobs(self.workers.kinds) >= self.settings.max_queued_jobs:
            raise QueueFullError(
                f"{self.settings.max_queued_jobs} jobs are queued or running; retry later",
            )
        job_id = self.queue.enqueue(kind, payload)
        self.workers.wake()
        return self.job(job_id)

    def job(self, job_id: str) -> JobOut:
        with self.db.session() as s:
            job = s.get(Job, job_id)
        if job is None:
            raise NotFoundError(f"no job {job_id!r}")
        url = None
        if job.result_id and job.kind in RESULT_ROUTES:
            url = f"/v1/{RESULT_ROUTES[job.kind]}/{job.result_id}"
        return JobOut(
            id=job.id,
            kind=job.kind,
            state=cast(JobState, job.state),
            progress=job.progress,
            attempts=job.attempts,
            error=job.error,
            result_url=url,
        )

    def notify(self, payload: dict[str, Any]) -> None:
        """Queue the webhook delivery of new alerts (not counted in the queue limit)."""
        self.queue.enqueue("webhook", payload)
        self.deliveries.wake()

    def _run_webhook(self, job_id: str, payload: dict[str, Any], progress: Progress) -> str:
        """POST each pending alert, retrying with a doubling wait; the outcome is on the alert."""
        with self.db.session() as s:
            net = s.get(Network, payload["network"])
            alerts = s.scalars(
                select(Alert).where(Alert.id.in_(payload["alerts"]), Alert.delivery == "pending")
            ).all()
        if net is None or not net.webhook_url:
            return job_id
        for k, alert in enumerate(alerts):
            body = {
                "network": {"id": net.id, "name": net.name},
                "alert": alert_out(alert).model_dump(mode="json"),
            }
            for attempt in range(1, self.settings.webhook_attempts + 1):
                try:
                    error = deliver(
                        net.webhook_url,
                        body,
                        secret=net.webhook_secret or "",
                        delivery_id=alert.id,
                        allow=self.settings.webhook_allow,
                    )
                except Exception as err:  # recorded as a failed attempt, never a lost alert
                    error = f"{type(err).__name__}: {err}"[:300]
                final = error is None or attempt == self.settings.webhook_attempts
                state = "delivered" if error is None else ("failed" if final else "pending")
                record = (
                    update(Alert)
                    .where(Alert.id == alert.id)
                    .values(delivery=state, delivery_attempts=attempt, delivery_error=error)
                )
                self.db.write(partial(Session.execute, statement=record))
                if final:
                    break
                time.sleep(self.settings.webhook_backoff_s * 2 ** (attempt - 1))
                progress(k / len(alerts))  # renews the lease while waiting
        return job_id

    # --- results --------------------------------------------------------------------------

    def _store(self, kind: str, request: dict[str, Any], result_json: str, result_id: str) -> str:
        """Store a result under ``result_id`` (a job's id: a re-run overwrites, never doubles)."""
        row = Analysis(id=result_id, kind=kind, request=request, result=result_json)
        self.db.write(lambda s: s.merge(row))
        return result_id

    def _load(self, kind: str, result_id: str) -> str:
        with self.db.session() as s:
            row = s.get(Analysis, result_id)
        if row is None or row.kind != kind:
            raise NotFoundError(f"no {kind} {result_id!r}")
        return row.result or "null"

    # --- series fits ----------------------------------------------------------------------

    def series_fit(self, req: SeriesFitRequest) -> SeriesFitResult | JobOut:
        """Fit now (white noise, or at most ``sync_series_records`` lines), else queue."""
        if req.noise == "white" or req.records() <= self.settings.sync_series_records:
            result = fit_series(req)
            result_id = self._store(
                "series", _series_request(req), result.model_dump_json(), uuid.uuid4().hex
            )
            return self.get_series_fit(result_id)
        return self.submit("series", req.payload())

    def _run_series(self, job_id: str, payload: dict[str, Any], progress: Progress) -> str:
        req = SeriesFitRequest.from_payload(payload)
        try:
            result = fit_series(req)
        except ServiceError as err:
            raise JobFailedError(problem_of(err)) from None
        progress(0.9)
        return self._store("series", _series_request(req), result.model_dump_json(), job_id)

    def get_series_fit(self, result_id: str) -> SeriesFitResult:
        return SeriesFitResult(
            id=result_id, result=SeriesFitOut.model_validate_json(self._load("series", result_id))
        )

    # --- analyses -------------------------------------------------------------------------

    def analysis(self, req: AnalysisRequest) -> AnalysisOut | JobOut:
        """Analyse now (at most ``sync_station_limit`` stations, within ``sync_budget_s``),
        else queue: an analysis that runs past the budget starts again as a job."""
        source, target = self._analysis_epochs(req)
        payload = req.model_dump(mode="json")
        if max(len(source), len(target)) > self.settings.sync_station_limit:
            return self.submit("analysis", payload)
        try:
            with time_budget(self.settings.sync_budget_s):
                result = compute(source, target, AnalysisOptions.from_mapping(req.model_dump()))
        except TimeBudgetError:
            log.info("analysis over the %g s budget: queued", self.settings.sync_budget_s)
            return self.submit("analysis", payload)
        return self.get_analysis(
            self._store("analysis", payload, result.model_dump_json(), uuid.uuid4().hex)
        )

    def _stations(self, ref: DatasetRef) -> StationSet:
        """A dataset's stations, within the station limit (TooManyStationsError otherwise)."""
        sset = self.store.stations(ref.dataset, ref.epoch)
        if len(sset) > self.settings.max_stations:
            raise TooManyStationsError(
                f"dataset {ref.dataset}: {len(sset)} stations, the limit is "
                f"{self.settings.max_stations}",
            )
        return sset

    def _analysis_epochs(self, req: AnalysisRequest) -> tuple[StationSet, StationSet]:
        return self._stations(req.source), self._stations(req.target)

    def _run_analysis(self, job_id: str, payload: dict[str, Any], progress: Progress) -> str:
        req = AnalysisRequest.model_validate(payload)
        try:
            source, target = self._analysis_epochs(req)
            result = compute(source, target, AnalysisOptions.from_mapping(req.model_dump()))
        except (ServiceError, GeodesyError) as err:
            raise JobFailedError(problem_of(err)) from None
        progress(0.9)
        return self._store("analysis", payload, result.model_dump_json(), job_id)

    def get_analysis(self, result_id: str) -> AnalysisOut:
        return AnalysisOut(
            id=result_id,
            result=SimilarityResponse.model_validate_json(self._load("analysis", result_id)),
        )

    def displacements_geojson(self, result_id: str, exaggeration: float) -> dict[str, Any]:
        return displacement_features(self.get_analysis(result_id).result, exaggeration)

    # --- batches --------------------------------------------------------------------------

    def batch(self, req: BatchRequest) -> JobOut:
        self._stations(req.reference)  # NotFound/TooManyStations now, not in the job
        for ref in req.epochs:
            self.store.get_row(ref.dataset)  # NotFoundError now rather than in the job
        return self.submit("batch", req.model_dump(mode="json"))

    def _run_batch(self, job_id: str, payload: dict[str, Any], progress: Progress) -> str:
        req = BatchRequest.model_validate(payload)
        try:
            reference = self._stations(req.reference)
        except ServiceError as err:
            raise JobFailedError(problem_of(err)) from None
        options = EstimationOptions.from_mapping(req.model_dump())
        epochs: dict[str, tuple[DatasetFiles, str | None]] = {}
        failed: dict[str, str] = {}
        for k, ref in enumerate(req.epochs):
            try:
                epochs[str(k)] = (self.store.files(ref.dataset), ref.epoch)
            except ServiceError as err:
                failed[str(k)] = err.detail
        done = [0]

        def advance(count: int) -> None:
            done[0] += count
            progress(done[0] / max(len(epochs), 1))

        estimates = reprocess(
            reference,
            list(epochs),
            partial(read_stored_epoch, epochs, self.settings.max_stations),
            options,
            scheduler=self.settings.dask_scheduler,
            progress=advance,
        )
        by_key = {e.key: e for e in estimates}
        rows = []
        for k, ref in enumerate(req.epochs):
            e = by_key.get(str(k))
            if e is None or e.error is not None or e.parameters is None or e.sigmas is None:
                rows.append(
                    BatchRow(
                        dataset=ref.dataset,
                        epoch=None,
                        n_stations=0,
                        parameters=None,
                        sigmas=None,
                        variance_factor=None,
                        error=failed.get(str(k)) or (e.error if e else None),
                    )
                )
                continue
            rows.append(
                BatchRow(
                    dataset=ref.dataset,
                    epoch=e.epoch,
                    n_stations=e.n_stations,
                    parameters=e.parameters.tolist(),
                    sigmas=e.sigmas.tolist(),
                    variance_factor=e.variance_factor,
                )
            )
        out = BatchOut(id="", parameter_names=list(PARAMETER_NAMES), rows=rows)
        return self._store("batch", payload, out.model_dump_json(), job_id)

    def get_batch(self, result_id: str) -> BatchOut:
        out = BatchOut.model_validate_json(self._load("batch", result_id))
        return out.model_copy(update={"id": result_id})

    def batch_csv(self, result_id: str) -> str:
        out = self.get_batch(result_id)
        buf = io.StringIO()
        write_estimates_csv(
            buf,
            (
                EpochEstimate(
                    row.dataset,
                    row.epoch,
                    row.n_stations,
                    None if row.parameters is None else np.array(row.parameters),
                    None if row.sigmas is None else np.array(row.sigmas),
                    row.variance_factor,
                    row.error,
                )
                for row in out.rows
            ),
            key_column="dataset",
        )
        return buf.getvalue()


def _series_request(req: SeriesFitRequest) -> dict[str, Any]:
    """What is kept of a fit's request beside its result: the options, not the file."""
    return {k: v for k, v in req.payload().items() if k != "text"}


def displacement_features(result: SimilarityResponse, exaggeration: float) -> dict[str, Any]:
    """Arrows (LineString) and 95 % ellipses (Polygon) of horizontal displacements for a map.

    Drawn lengths are the displacement times ``exaggeration`` (default 1000: 1 mm -> 1 m);
    the true values are in the properties.
    """
    if result.axes == "xyz":
        raise NotGeocentricError(NOT_GEOCENTRIC)
    xyz = np.array([s.xyz_m for s in result.stations])
    lon, lat, _ = ecef2geodetic(xyz)
    R = ecef2enu_matrix(lon, lat)
    features = []
    angles = np.linspace(0.0, 2 * np.pi, 37)
    for k, s in enumerate(result.stations):
        e, n, _ = s.displacement_enu_m
        tip_enu = exaggeration * np.array([e, n, 0.0])
        ell = s.ellipse
        az = np.radians(ell.azimuth_deg)
        a, b = exaggeration * ell.semi_major_95_m, exaggeration * ell.semi_minor_95_m
        ring_enu = np.stack(
            [
                tip_enu[0] + a * np.cos(angles) * np.sin(az) + b * np.sin(angles) * np.cos(az),
                tip_enu[1] + a * np.cos(angles) * np.cos(az) - b * np.sin(angles) * np.sin(az),
                np.zeros_like(angles),
            ],
            axis=1,
        )
        pts = xyz[k] + np.vstack([tip_enu[None], ring_enu]) @ R[k]  # ENU -> ECEF (R is orthonormal)
        plon, plat, _ = ecef2geodetic(pts)
        props = {
            "id": s.id,
            "moved": s.moved,
            "significant": s.significant,
            "p_value": s.p_value,
            "displacement_enu_mm": [1e3 * v for v in s.displacement_enu_m],
            "sigma_enu_mm": [1e3 * v for v in s.sigma_enu_m],
            "exaggeration": exaggeration,
        }
        features.append(
            {
                "type": "Feature",
                "properties": {**props, "kind": "arrow"},
                "geometry": {
                    "type": "LineString",
                    "coordinates": [
                        [float(lon[k]), float(lat[k])],
                        [float(plon[0]), float(plat[0])],
                    ],
                },
            }
        )
        features.append(
            {
                "type": "Feature",
                "properties": {**props, "kind": "ellipse95"},
                "geometry": {
                    "type": "Polygon",
                    "coordinates": [
                        [[float(x), float(y)] for x, y in zip(plon[1:], plat[1:], strict=True)]
                    ],
                },
            }
        )
    return {"type": "FeatureCollection", "features": features}
