"""Analyses and batches: run at once or as background jobs with progress, stored in the database."""

from __future__ import annotations

import csv
import datetime as dt
import io
import uuid
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np

from app.config import Settings
from app.db import Analysis, Database, Job
from app.errors import ProblemError
from app.schemas import (
    AnalysisOut,
    AnalysisRequest,
    BatchOut,
    BatchRequest,
    BatchRow,
    DatasetRef,
    JobOut,
    SimilarityResponse,
)
from app.services.datasets import NOT_GEOCENTRIC, DatasetStore
from app.services.similarity import compute
from geodesy.exceptions import GeodesyError
from geodesy.frames import ecef2enu_matrix, ecef2geodetic
from geodesy.options import AnalysisOptions, EstimationOptions
from geodesy.pairing import pair_epochs
from geodesy.similarity import PARAMETER_NAMES
from geodesy.stations import StationSet


def _now() -> dt.datetime:
    return dt.datetime.now(dt.UTC)


class JobRunner:
    """A thread pool plus the job rows that report on it."""

    def __init__(self, db: Database, settings: Settings, store: DatasetStore) -> None:
        self.db, self.settings, self.store = db, settings, store
        self.pool = ThreadPoolExecutor(
            max_workers=settings.max_concurrent_jobs, thread_name_prefix="job"
        )

    def shutdown(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)

    # --- jobs ---------------------------------------------------------------------------

    def submit(self, kind: str, work: Callable[[Callable[[float], None]], str]) -> JobOut:
        if self.db.active_jobs() >= self.settings.max_queued_jobs:
            raise ProblemError(
                429,
                "Too many requests",
                f"{self.settings.max_queued_jobs} jobs are queued or running; retry later",
            )
        job = Job(id=uuid.uuid4().hex, kind=kind, state="queued", progress=0.0)
        with self.db.session.begin() as s:
            s.add(job)
        self.pool.submit(self._run, job.id, work)
        return self.job(job.id)

    def _update(self, job_id: str, **values: Any) -> None:
        with self.db.session.begin() as s:
            job = s.get(Job, job_id)
            if job is None:  # the row is written before the work is submitted
                raise RuntimeError(f"job {job_id} has no row")
            for k, v in values.items():
                setattr(job, k, v)
            job.updated = _now()

    def _run(self, job_id: str, work: Callable[[Callable[[float], None]], str]) -> None:
        self._update(job_id, state="running")
        try:
            result_id = work(lambda fraction: self._update(job_id, progress=float(fraction)))
        except ProblemError as err:
            self._update(
                job_id,
                state="failed",
                error={"title": err.title, "status": err.status, "detail": err.detail},
            )
        except GeodesyError as err:
            self._update(
                job_id,
                state="failed",
                error={"title": "Invalid data", "status": 422, "detail": str(err)},
            )
        except Exception as err:
            self._update(
                job_id,
                state="failed",
                error={
                    "title": "Internal error",
                    "status": 500,
                    "detail": f"{type(err).__name__}: {err}",
                },
            )
        else:
            self._update(job_id, state="succeeded", progress=1.0, result_id=result_id)

    def job(self, job_id: str) -> JobOut:
        with self.db.session() as s:
            job = s.get(Job, job_id)
        if job is None:
            raise ProblemError(404, "Not found", f"no job {job_id!r}")
        url = None
        if job.result_id:
            url = f"/v1/{'analyses' if job.kind == 'analysis' else 'batches'}/{job.result_id}"
        return JobOut(
            id=job.id,
            kind=job.kind,
            state=job.state,
            progress=job.progress,
            error=job.error,
            result_url=url,
        )

    # --- results --------------------------------------------------------------------------

    def _store(self, kind: str, request: dict[str, Any], result_json: str) -> str:
        row = Analysis(id=uuid.uuid4().hex, kind=kind, request=request, result=result_json)
        with self.db.session.begin() as s:
            s.add(row)
        return row.id

    def _load(self, kind: str, result_id: str) -> str:
        with self.db.session() as s:
            row = s.get(Analysis, result_id)
        if row is None or row.kind != kind:
            raise ProblemError(404, "Not found", f"no {kind} {result_id!r}")
        return row.result or "null"

    # --- analyses -------------------------------------------------------------------------

    def analysis(self, req: AnalysisRequest) -> AnalysisOut | JobOut:
        source = self.store.stations(req.source.dataset, req.source.epoch)
        target = self.store.stations(req.target.dataset, req.target.epoch)
        n = max(len(source), len(target))
        if n > self.settings.max_stations:
            raise ProblemError(
                422, "Too many stations", f"{n} stations, the limit is {self.settings.max_stations}"
            )
        payload = req.model_dump(mode="json")
        options = AnalysisOptions.from_mapping(req.model_dump())

        def work(progress: Callable[[float], None]) -> str:
            result = compute(source, target, options)
            progress(0.9)
            return self._store("analysis", payload, result.model_dump_json())

        if n <= self.settings.sync_station_limit:
            return self.get_analysis(work(lambda _: None))
        return self.submit("analysis", work)

    def get_analysis(self, result_id: str) -> AnalysisOut:
        return AnalysisOut(
            id=result_id,
            result=SimilarityResponse.model_validate_json(self._load("analysis", result_id)),
        )

    def displacements_geojson(self, result_id: str, exaggeration: float) -> dict[str, Any]:
        return displacement_features(self.get_analysis(result_id).result, exaggeration)

    # --- batches --------------------------------------------------------------------------

    def batch(self, req: BatchRequest) -> JobOut:
        reference = self.store.stations(req.reference.dataset, req.reference.epoch)
        for ref in req.epochs:
            self.store.get_row(ref.dataset)  # 404 now rather than in the job
        payload = req.model_dump(mode="json")
        options = EstimationOptions.from_mapping(req.model_dump())

        def work(progress: Callable[[float], None]) -> str:
            rows = []
            for k, ref in enumerate(req.epochs):
                rows.append(self._batch_row(reference, ref, options))
                progress((k + 1) / len(req.epochs))
            out = BatchOut(id="", parameter_names=list(PARAMETER_NAMES), rows=rows)
            return self._store("batch", payload, out.model_dump_json())

        return self.submit("batch", work)

    def _batch_row(
        self, reference: StationSet, ref: DatasetRef, options: EstimationOptions
    ) -> BatchRow:
        try:
            target = self.store.stations(ref.dataset, ref.epoch)
            pair = pair_epochs(reference, target)
            s, t = pair.source, pair.target
            r = pair.estimate(options)
        except (GeodesyError, ProblemError) as err:
            return BatchRow(
                dataset=ref.dataset,
                epoch=None,
                n_stations=0,
                parameters=None,
                sigmas=None,
                variance_factor=None,
                error=str(err),
            )
        epoch = t.epoch
        return BatchRow(
            dataset=ref.dataset,
            epoch=epoch,
            n_stations=len(s),
            parameters=r.parameters.tolist(),
            sigmas=r.reported_sigmas.tolist(),
            variance_factor=r.variance_factor,
        )

    def get_batch(self, result_id: str) -> BatchOut:
        out = BatchOut.model_validate_json(self._load("batch", result_id))
        return out.model_copy(update={"id": result_id})

    def batch_csv(self, result_id: str) -> str:
        out = self.get_batch(result_id)
        buf = io.StringIO()
        w = csv.writer(buf)
        names = out.parameter_names
        w.writerow(
            [
                "dataset",
                "epoch_year",
                "n_stations",
                *names,
                *[f"sigma_{n}" for n in names],
                "variance_factor",
                "error",
            ]
        )
        for row in out.rows:
            blank: list[float | None] = [None] * len(names)
            p = row.parameters or blank
            sg = row.sigmas or blank
            w.writerow(
                [
                    row.dataset,
                    row.epoch,
                    row.n_stations,
                    *p,
                    *sg,
                    row.variance_factor,
                    row.error or "",
                ]
            )
        return buf.getvalue()


def displacement_features(result: SimilarityResponse, exaggeration: float) -> dict[str, Any]:
    """Arrows (LineString) and 95 % ellipses (Polygon) of horizontal displacements for a map.

    Drawn lengths are the displacement times ``exaggeration`` (default 1000: 1 mm -> 1 m);
    the true values are in the properties.
    """
    if result.axes == "xyz":
        raise ProblemError(422, "Not geocentric", NOT_GEOCENTRIC)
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
