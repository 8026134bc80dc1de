"""Settings from environment variables with the ``GEODESY_`` prefix."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from app.services.webhooks import IPNetwork, allowed_networks


class Settings(BaseSettings):
    """Service settings; every field can be set as ``GEODESY_<NAME>``."""

    model_config = SettingsConfigDict(env_prefix="GEODESY_", frozen=True)

    data_dir: Path = Field(Path("var"), description="Directory of the database and uploaded files.")
    database_url: str | None = Field(
        None, description="SQLAlchemy URL; default: SQLite file geodesy.db in data_dir."
    )
    max_upload_mb: float = Field(64.0, description="Largest upload (MiB), checked while streaming.")
    body_total_timeout_s: float = Field(
        300.0,
        gt=0,
        description="Longest time (s) for a whole request body (64 MiB in 300 s is 220 KB/s): "
        "a client trickling its body is answered 408 and disconnected.",
    )
    body_timeout_s: float = Field(
        30.0,
        gt=0,
        description="Longest wait (s) for the next part of a request body: a client that "
        "stops sending mid-body is answered 408 and disconnected.",
    )
    max_request_mb: float = Field(16.0, description="Largest JSON request body (MiB).")
    max_stations: int = Field(20000, description="Most stations per epoch in one request.")
    sync_station_limit: int = Field(
        200, description="Analyses with more stations than this run as background jobs."
    )
    sync_series_records: int = Field(
        1000,
        description="Series fits with more records than this (and a correlated noise model) run "
        "as background jobs.",
    )
    sync_budget_s: float = Field(
        20.0,
        gt=0,
        description="Longest time (s) a computation answered at once may run (POST "
        "/v1/similarity, /v1/analyses, /v1/triangulations; geodesy.budget): past it an analysis "
        "of stored datasets goes on as a background job, the others answer 422.",
    )
    max_concurrent_jobs: int = Field(2, description="Worker threads for jobs.")
    webhook_threads: int = Field(
        2,
        ge=1,
        description="Threads that deliver webhooks, apart from the job threads (a slow "
        "receiver holds one of these, never a job's).",
    )
    dask_scheduler: str | None = Field(
        None,
        description="Address of a dask.distributed scheduler (tcp://host:8786) that runs the "
        "epochs of batch jobs as its tasks (its workers must reach the data directory); "
        "none: in the job's thread.",
    )
    max_queued_jobs: int = Field(16, description="Jobs queued or running before 429 is returned.")
    job_lease_s: float = Field(
        30.0,
        gt=0,
        description="Lease of a claimed job (s): renewed every third of it while the worker "
        "lives; a job whose lease ran out is claimed again by any worker.",
    )
    job_max_attempts: int = Field(
        3, ge=1, description="Claims of one job before it is failed (a worker died every time)."
    )
    job_poll_s: float = Field(0.5, gt=0, description="How often an idle worker looks for jobs (s).")
    webhook_attempts: int = Field(
        5, ge=1, description="Tries to POST an alert to a network's webhook_url."
    )
    webhook_backoff_s: float = Field(
        0.5, gt=0, description="Wait before the second try (s), doubled before each next one."
    )
    webhook_allow_networks: str = Field(
        "",
        description="Comma-separated CIDRs (127.0.0.1/32,10.1.0.0/16) that webhooks may go to "
        "although they are not public addresses; empty: public addresses only.",
    )
    stale_upload_s: float = Field(
        3600.0,
        gt=0,
        description="Age (s) after which a staging folder of an upload that no live process "
        "owns is removed at start.",
    )
    api_keys: str = Field("", description="Comma-separated API keys; empty: no authentication.")
    api_keys_file: Path | None = Field(None, description="File with one API key per line.")
    load_samples: bool = Field(False, description="Load the sample data as datasets at start.")
    sample_network_days: int = Field(
        0,
        ge=0,
        le=3650,
        description="With load_samples: days of the synthetic monitoring network to load "
        "(geodesy.samples.synthetic_monitoring_epochs); 0: none.",
    )
    tile_url: str | None = Field(
        None,
        pattern=r"^https?://[^\s\"'<>]*\{z\}[^\s\"'<>]*$",
        description="Base map of the dashboard's plan: a tile URL template "
        "(https://tiles.example.org/{z}/{x}/{y}.png) the browser loads tiles from. Unset: no "
        "base map, the dashboard fetches nothing from outside this service.",
    )
    tile_attribution: str = Field(
        "", max_length=300, description="Attribution text shown with the base map's tiles."
    )
    log_level: str = Field("INFO", description="Level of the geodesy loggers (DEBUG ... ERROR).")
    log_format: Literal["text", "json"] = Field(
        "text", description="text or json (one object per line)."
    )
    metrics: bool = Field(
        True, description="Serve GET /metrics (Prometheus text; behind the API key when set)."
    )
    workers: int = Field(1, ge=1, description="Server processes of `python -m app`.")
    max_connections: int = Field(
        1000, ge=1, description="Concurrent connections per process before 503 (`python -m app`)."
    )
    keep_alive_s: int = Field(
        5, gt=0, description="Idle keep-alive connections are closed after this (s)."
    )
    header_timeout_s: float = Field(
        10.0,
        gt=0,
        description="A request's line and headers must arrive within this (s) of its first "
        "byte, else the connection is closed (`python -m app`; app.protocol).",
    )
    allowed_hosts: str = Field(
        "localhost,127.0.0.1,::1",
        description="Comma-separated host names the service answers to (the Host header; "
        "'*': any). Serving a network or behind a proxy: add the names clients use.",
    )
    allowed_origins: str = Field(
        "",
        description="Comma-separated origins (https://dash.example.org) of other sites' pages "
        "that may POST, PUT, PATCH or DELETE here; empty: only the service's own.",
    )
    host: str = Field("127.0.0.1", description="Bind address of `python -m app`.")
    port: int = Field(8000, description="Port of `python -m app`.")

    @field_validator("webhook_allow_networks")
    @classmethod
    def _networks(cls, value: str) -> str:
        allowed_networks(value)  # a ValueError names the entry that is not a network
        return value

    @property
    def webhook_allow(self) -> tuple[IPNetwork, ...]:
        """:attr:`webhook_allow_networks` parsed."""
        return allowed_networks(self.webhook_allow_networks)

    @property
    def resolved_database_url(self) -> str:
        return self.database_url or f"sqlite:///{(self.data_dir / 'geodesy.db').resolve()}"

    def keys(self) -> tuple[str, ...]:
        """The configured API keys (environment and file)."""
        keys = [k.strip() for k in self.api_keys.split(",") if k.strip()]
        if self.api_keys_file is not None:
            keys += [ln.strip() for ln in self.api_keys_file.read_text().splitlines() if ln.strip()]
        return tuple(keys)
