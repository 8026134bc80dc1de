"""The application factory: ``uvicorn --factory app.main:create_app``.

Importing this module builds nothing: the database, the data directory and the job
threads are made by :func:`create_app`, once per application.
"""

from __future__ import annotations

import gc
import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from functools import partial
from typing import BinaryIO, cast

from fastapi import Depends, FastAPI
from fastapi.staticfiles import StaticFiles

from app import errors
from app.config import Settings
from app.db import Database
from app.limits import BodySizeLimit, PrintableTarget
from app.observability import Metrics, RequestLog, configure_logging
from app.routers import (
    analyses,
    dashboard,
    datasets,
    docs,
    health,
    networks,
    series,
    similarity,
    triangulation,
)
from app.routers import metrics as metrics_router
from app.routers.dashboard import STATIC
from app.schemas import COMMON_ERRORS, LevelsIn, NetworkIn, ThresholdsIn
from app.security import BrowserGuard, api_key_problem, known_query_only, require_api_key
from app.services.datasets import DatasetStore
from app.services.errors import ServiceError
from app.services.jobs import JobRunner
from app.services.networks import NetworkService
from geodesy.allocator import keep_freed_memory
from geodesy.samples import (
    SAMPLE_DATASETS,
    SYNTHETIC_NETWORK,
    sample,
    synthetic_monitoring_epochs,
)
from geodesy.stations import StationSet

log = logging.getLogger("geodesy.app")


def create_app(settings: Settings | None = None) -> FastAPI:
    """Build the service; tests pass their own ``Settings``.

    At start (the lifespan), each process migrates the schema, removes stale upload
    staging folders, loads the samples if asked (all three one process at a time) and
    starts its job workers; at shutdown the workers finish their jobs.
    """
    settings = settings or Settings()
    configure_logging(settings.log_level, settings.log_format)
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    db = Database(settings.resolved_database_url)
    store = DatasetStore(
        db, settings.data_dir, stale_s=settings.stale_upload_s, max_stations=settings.max_stations
    )
    metrics = Metrics()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        db.upgrade()
        with db.exclusive():
            store.cleanup()
            if settings.load_samples:
                _load_samples(store)
                _load_sample_network(app.state.networks, store, settings.sample_network_days)
        app.state.jobs.start()
        # what is alive now (modules, the app) lives as long as the process: keep it out of
        # the collector's full passes, which otherwise walk it during large responses (a
        # 3,650-point series: p50 58 -> 4x ms over HTTP, bench_monitoring.py)
        gc.freeze()
        keep_freed_memory()  # large estimates reuse freed memory (geodesy.allocator)
        yield
        app.state.jobs.shutdown()

    app = FastAPI(
        title="geodesy",
        version="0.1.0",
        summary="Maximum-likelihood 3-D similarity and deformation analysis of station networks.",
        description=(
            "ECEF coordinates in metres, covariances in m^2, rotations in mas, scale in ppb, "
            "position-vector convention: target = scale * R @ source + translation. "
            "Errors are RFC 9457 problem documents (application/problem+json). Send the API "
            "key in X-API-Key when the service is configured with keys."
        ),
        lifespan=lifespan,
        responses=COMMON_ERRORS,
        docs_url=None,  # served from the vendored assets (app/routers/docs.py)
        redoc_url=None,
    )
    app.state.settings, app.state.db, app.state.store = settings, db, store
    app.state.jobs = JobRunner(db, settings, store)
    app.state.networks = NetworkService(
        db,
        store,
        settings.max_stations,
        notify=app.state.jobs.notify,
        webhook_allow=settings.webhook_allow,
    )
    app.state.api_keys = settings.keys()
    app.state.metrics = metrics
    store.on_ingest = metrics.ingested.inc
    errors.install(app, guard=api_key_problem)
    app.add_middleware(
        BodySizeLimit,
        upload_bytes=int(settings.max_upload_mb * 2**20),
        body_bytes=int(settings.max_request_mb * 2**20),
        read_timeout_s=settings.body_timeout_s,
        total_timeout_s=settings.body_total_timeout_s,
    )
    app.add_middleware(
        BrowserGuard,
        allowed_hosts=_names(settings.allowed_hosts, settings.host),
        allowed_origins=_names(settings.allowed_origins),
    )
    app.add_middleware(PrintableTarget)
    app.add_middleware(RequestLog, metrics=metrics)
    app.include_router(health.router, dependencies=[Depends(known_query_only)])
    app.include_router(dashboard.router)
    app.include_router(docs.router)
    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    guarded = [Depends(require_api_key), Depends(known_query_only)]
    if settings.metrics:
        app.include_router(metrics_router.router, dependencies=guarded)
    for module in (similarity, datasets, analyses, triangulation, networks, series):
        app.include_router(module.router, prefix="/v1", dependencies=guarded)
    return app


def _load_samples(store: DatasetStore) -> None:
    for rel in SAMPLE_DATASETS:
        if store.find_by_name(rel) is None:
            resource = sample(rel)
            with resource.open("rb") as fh:
                try:
                    store.add([(resource.name, cast(BinaryIO, fh))], name=rel, format=None)
                except ServiceError as err:  # e.g. over GEODESY_MAX_STATIONS
                    log.warning("sample %s not loaded: %s", rel, err.detail)


def _load_sample_network(networks: NetworkService, store: DatasetStore, days: int) -> None:
    """The synthetic monitoring network (``days`` daily epochs), once."""
    if days == 0 or any(n.name == SYNTHETIC_NETWORK for n in networks.all()):
        return
    net = networks.create(
        NetworkIn(
            name=SYNTHETIC_NETWORK,
            options={"alpha": 0.001},
            thresholds=ThresholdsIn(
                horizontal_mm=LevelsIn(warning=10.0, alarm=20.0),
                vertical_mm=LevelsIn(warning=30.0, alarm=60.0),
            ),
        )
    )
    for day, sset in enumerate(synthetic_monitoring_epochs(days)):
        name = f"synthetic-day-{day:03d}"
        networks.ingest(net.id, partial(_add_stations, store, sset, name, net.id), None)
        if (day + 1) % 50 == 0:
            log.info("sample network: %d of %d epochs", day + 1, days)


def _add_stations(store: DatasetStore, sset: StationSet, name: str, network_id: str) -> str:
    return store.add_stations(sset, name=name, network_id=network_id).id


def _names(text: str, *more: str) -> list[str]:
    """Comma-separated names, and ``more`` (a bind address that names a host)."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    return names + [m for m in more if m not in ("", "0.0.0.0", "::")]
