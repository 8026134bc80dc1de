"""The application factory: ``uvicorn --factory app.main:create_app``.

Importing this module builds nothing: the database, the data directory and the job
threads are made by :func:`create_app`, once per application.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import BinaryIO, cast

from fastapi import Depends, FastAPI

from app import errors
from app.config import Settings
from app.db import Database
from app.limits import BodySizeLimit
from app.routers import analyses, datasets, health, similarity, triangulation
from app.security import require_api_key
from app.services.datasets import DatasetStore
from app.services.jobs import JobRunner
from geodesy.samples import SAMPLE_DATASETS, sample


def create_app(settings: Settings | None = None) -> FastAPI:
    """Build the service; tests pass their own ``Settings``."""
    settings = settings or Settings()
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    db = Database(settings.resolved_database_url)
    store = DatasetStore(db, settings.data_dir)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        db.recover()  # jobs a previous process left running are failed, never running forever
        store.cleanup()
        if settings.load_samples:
            _load_samples(store)
        yield
        app.state.jobs.shutdown()

    app = FastAPI(
        title="geodesy",
        version="0.1.0",
        summary="Maximum-likelihood 3-D similarity and deformation analysis of station networks.",
        description=(
            "ECEF coordinates in metres, covariances in m^2, rotations in mas, scale in ppb, "
            "position-vector convention: target = scale * R @ source + translation. "
            "Errors are RFC 9457 problem documents. Send the API key in X-API-Key when the "
            "service is configured with keys."
        ),
        lifespan=lifespan,
    )
    app.state.settings, app.state.db, app.state.store = settings, db, store
    app.state.jobs = JobRunner(db, settings, store)
    app.state.api_keys = settings.keys()
    errors.install(app)
    app.add_middleware(
        BodySizeLimit,
        upload_bytes=int(settings.max_upload_mb * 2**20),
        body_bytes=int(settings.max_request_mb * 2**20),
    )
    app.include_router(health.router)
    guarded = [Depends(require_api_key)]
    for module in (similarity, datasets, analyses, triangulation):
        app.include_router(module.router, prefix="/v1", dependencies=guarded)
    return app


def _load_samples(store: DatasetStore) -> None:
    for rel in SAMPLE_DATASETS:
        if store.find_by_name(rel) is None:
            resource = sample(rel)
            with resource.open("rb") as fh:
                store.add([(resource.name, cast(BinaryIO, fh))], name=rel, format=None)
