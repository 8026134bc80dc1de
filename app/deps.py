"""Dependencies shared by the routers."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from app.config import Settings
from app.services.datasets import DatasetStore
from app.services.jobs import JobRunner
from app.services.networks import NetworkService


def get_settings(request: Request) -> Settings:
    return request.app.state.settings


def get_store(request: Request) -> DatasetStore:
    return request.app.state.store


def get_jobs(request: Request) -> JobRunner:
    return request.app.state.jobs


def get_networks(request: Request) -> NetworkService:
    return request.app.state.networks


SettingsDep = Annotated[Settings, Depends(get_settings)]
StoreDep = Annotated[DatasetStore, Depends(get_store)]
JobsDep = Annotated[JobRunner, Depends(get_jobs)]
NetworksDep = Annotated[NetworkService, Depends(get_networks)]
