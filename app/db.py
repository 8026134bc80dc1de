"""Persistence: SQLAlchemy tables for datasets, analyses, batches and jobs."""

from __future__ import annotations

import datetime as dt
from typing import Any, cast

from sqlalchemy import JSON, DateTime, Float, String, Text, create_engine, select, update
from sqlalchemy.engine import CursorResult, Engine
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, sessionmaker


class Base(DeclarativeBase):
    pass


def _now() -> dt.datetime:
    return dt.datetime.now(dt.UTC)


class Dataset(Base):
    __tablename__ = "datasets"
    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    format: Mapped[str] = mapped_column(String(16))
    files: Mapped[list[str]] = mapped_column(JSON)  # stored file names, relative to the dataset dir
    original_names: Mapped[list[str]] = mapped_column(JSON)
    summary: Mapped[dict[str, Any]] = mapped_column(JSON)
    created: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=_now)


class Analysis(Base):
    __tablename__ = "analyses"
    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    kind: Mapped[str] = mapped_column(String(16))  # "analysis" or "batch"
    request: Mapped[dict[str, Any]] = mapped_column(JSON)
    result: Mapped[str | None] = mapped_column(Text, nullable=True)  # JSON text, exact floats
    created: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=_now)


class Job(Base):
    __tablename__ = "jobs"
    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    kind: Mapped[str] = mapped_column(String(16))
    state: Mapped[str] = mapped_column(String(16))  # queued, running, succeeded, failed
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    error: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    result_id: Mapped[str | None] = mapped_column(String(32), nullable=True)
    created: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=_now)
    updated: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=_now)


class Database:
    """Engine and session factory; ``recover()`` fails jobs a dead server left running."""

    def __init__(self, url: str) -> None:
        kwargs: dict[str, Any] = {}
        if url.startswith("sqlite"):
            kwargs["connect_args"] = {"check_same_thread": False}
        self.engine: Engine = create_engine(url, **kwargs)
        Base.metadata.create_all(self.engine)
        self.session = sessionmaker(self.engine, expire_on_commit=False)

    def recover(self) -> int:
        """Mark jobs left queued/running by a previous process as failed; returns how many."""
        with self.session.begin() as s:
            result = s.execute(
                update(Job)
                .where(Job.state.in_(("queued", "running")))
                .values(
                    state="failed",
                    updated=_now(),
                    error={
                        "title": "Interrupted",
                        "detail": "the server stopped while the job ran",
                    },
                )
            )
            return cast(CursorResult[Any], result).rowcount or 0

    def active_jobs(self) -> int:
        with self.session() as s:
            return len(s.scalars(select(Job.id).where(Job.state.in_(("queued", "running")))).all())
