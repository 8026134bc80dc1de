"""Settings from environment variables with the ``GEODESY_`` prefix."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    """Service settings; every field can be set as ``GEODESY_<NAME>``."""

    model_config = SettingsConfigDict(env_prefix="GEODESY_", frozen=True)

    data_dir: Path = Field(Path("var"), description="Directory of the database and uploaded files.")
    database_url: str | None = Field(
        None, description="SQLAlchemy URL; default: SQLite file geodesy.db in data_dir."
    )
    max_upload_mb: float = Field(64.0, description="Largest upload (MiB), checked while streaming.")
    max_request_mb: float = Field(16.0, description="Largest JSON request body (MiB).")
    max_stations: int = Field(20000, description="Most stations per epoch in one request.")
    sync_station_limit: int = Field(
        200, description="Analyses with more stations than this run as background jobs."
    )
    max_concurrent_jobs: int = Field(2, description="Worker threads for jobs.")
    max_queued_jobs: int = Field(16, description="Jobs queued or running before 429 is returned.")
    api_keys: str = Field("", description="Comma-separated API keys; empty: no authentication.")
    api_keys_file: Path | None = Field(None, description="File with one API key per line.")
    load_samples: bool = Field(False, description="Load the sample data as datasets at start.")
    host: str = Field("127.0.0.1", description="Bind address of `python -m app`.")
    port: int = Field(8000, description="Port of `python -m app`.")

    @property
    def resolved_database_url(self) -> str:
        return self.database_url or f"sqlite:///{(self.data_dir / 'geodesy.db').resolve()}"

    def keys(self) -> tuple[str, ...]:
        """The configured API keys (environment and file)."""
        keys = [k.strip() for k in self.api_keys.split(",") if k.strip()]
        if self.api_keys_file is not None:
            keys += [ln.strip() for ln in self.api_keys_file.read_text().splitlines() if ln.strip()]
        return tuple(keys)
