"""Persistence: tables, the engine (SQLite tuned for several processes, or PostgreSQL) and
schema migrations (Alembic, applied at start under a lock).

SQLite is the single-machine default: WAL journal (readers never block the writer),
``busy_timeout`` and ``BEGIN IMMEDIATE`` for every transaction (a writer waits for
the lock instead of failing on an upgrade from a read lock), and a bounded retry of a
transaction that still meets ``database is locked``. Any other SQLAlchemy URL
(``postgresql+psycopg://...``) works unchanged.
"""

from __future__ import annotations

import datetime as dt
import fcntl
import logging
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TypeVar

from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from sqlalchemy import (
    JSON,
    BigInteger,
    DateTime,
    Float,
    ForeignKey,
    Integer,
    String,
    Text,
    create_engine,
    event,
    func,
    inspect,
    select,
    text,
)
from sqlalchemy.engine import Connection, Engine
from sqlalchemy.exc import OperationalError
from sqlalchemy.orm import DeclarativeBase, Mapped, Session, mapped_column, sessionmaker

log = logging.getLogger("geodesy.db")
MIGRATIONS = Path(__file__).resolve().parent / "migrations"
SQLITE_BUSY_TIMEOUT_MS = 30_000
LOCKED_RETRIES = 5
ADVISORY_LOCK_KEY = 7_272_741  # PostgreSQL advisory lock of start-up work
T = TypeVar("T")


class Base(DeclarativeBase):
    pass


def now() -> dt.datetime:
    """The current time, UTC."""
    return dt.datetime.now(dt.UTC)


def _network_key() -> ForeignKey:
    """The network a row belongs to: it goes with the network (migration 0007)."""
    return ForeignKey("networks.id", ondelete="CASCADE")


class Dataset(Base):
    __tablename__ = "datasets"
    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    format: Mapped[str] = mapped_column(String(16))
    files: Mapped[list[str]] = mapped_column(JSON)  # stored file names, relative to the dataset dir
    original_names: Mapped[list[str]] = mapped_column(JSON)
    summary: Mapped[dict[str, Any]] = mapped_column(JSON)
    # the network whose ingest stored it (an orphan when no epoch of it came to hold it)
    network_id: Mapped[str | None] = mapped_column(
        String(32), ForeignKey("networks.id", ondelete="SET NULL"), nullable=True
    )
    created: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=now)


class Analysis(Base):
    __tablename__ = "analyses"
    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    kind: Mapped[str] = mapped_column(String(16))  # "analysis" or "batch"
    request: Mapped[dict[str, Any]] = mapped_column(JSON)
    result: Mapped[str | None] = mapped_column(Text, nullable=True)  # JSON text, exact floats
    created: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=now)


class Job(Base):
    """A unit of background work: queued, claimed by a worker under a lease, finished.

    ``payload`` is everything the job function needs (the request as JSON), so that a
    job whose worker died can run again anywhere; ``attempts`` counts the claims.
    """

    __tablename__ = "jobs"
    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    kind: Mapped[str] = mapped_column(String(16))
    state: Mapped[str] = mapped_column(String(16), index=True)  # queued running succeeded failed
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    error: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    result_id: Mapped[str | None] = mapped_column(String(32), nullable=True)
    payload: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    worker: Mapped[str | None] = mapped_column(String(64), nullable=True)
    lease_expires: Mapped[dt.datetime | None] = mapped_column(DateTime(timezone=True))
    created: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=now)
    updated: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=now)


class Network(Base):
    """A monitoring network: analysis options, levels, the reference epoch."""

    __tablename__ = "networks"
    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    options: Mapped[dict[str, Any]] = mapped_column(JSON)
    thresholds: Mapped[dict[str, Any]] = mapped_column(JSON)
    reference_dataset: Mapped[str | None] = mapped_column(String(32), nullable=True)
    reference_epoch: Mapped[float | None] = mapped_column(Float, nullable=True)
    # {"model", "training": {"start", "end"} (decimal years), "noise"}; None: model epoch
    reference: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    # {"epochs": k, "of": m}; None: 1 of 1 (networks made before persistence)
    persistence: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    webhook_url: Mapped[str | None] = mapped_column(String(2000), nullable=True)
    # HMAC-SHA256 key of the webhook's signatures (app.services.webhooks)
    webhook_secret: Mapped[str | None] = mapped_column(String(64), nullable=True)
    created: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=now)


class NetworkEpoch(Base):
    """One epoch of a network; ``epoch_key`` is the epoch in units of 1e-5 yr (5 min)."""

    __tablename__ = "network_epochs"
    network_id: Mapped[str] = mapped_column(String(32), _network_key(), primary_key=True)
    epoch_key: Mapped[int] = mapped_column(BigInteger, primary_key=True)
    epoch: Mapped[float] = mapped_column(Float)
    dataset_id: Mapped[str] = mapped_column(String(32))
    parameters: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    axes: Mapped[str | None] = mapped_column(String(8), nullable=True)
    created: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=now)


class StationEpoch(Base):
    """A station at an epoch: displacement from the reference epoch (mm, reporting axes)."""

    __tablename__ = "station_epochs"
    network_id: Mapped[str] = mapped_column(String(32), _network_key(), primary_key=True)
    station: Mapped[str] = mapped_column(String(64), primary_key=True)
    epoch_key: Mapped[int] = mapped_column(BigInteger, primary_key=True)
    epoch: Mapped[float] = mapped_column(Float)
    state: Mapped[str] = mapped_column(String(16))  # held (geodesy.monitoring.hold_states)
    raw_state: Mapped[str | None] = mapped_column(String(16), nullable=True)
    # component k of the network's axes (E, N, U; x, y, z for local frames), mm (0008)
    displacement_1_mm: Mapped[float] = mapped_column(Float)
    displacement_2_mm: Mapped[float] = mapped_column(Float)
    displacement_3_mm: Mapped[float] = mapped_column(Float)
    sigma_1_mm: Mapped[float] = mapped_column(Float)
    sigma_2_mm: Mapped[float] = mapped_column(Float)
    sigma_3_mm: Mapped[float] = mapped_column(Float)
    p_value: Mapped[float] = mapped_column(Float)


class StationSummary(Base):
    """What status needs of a station without reading its series: the latest epoch, the
    state there, and the weighted sums of the velocity fit
    (``geodesy.monitoring.trend_from_sums``), in the order sw, swt, swtt, swy, swyt, swyy,
    three components each; ``t`` in years from the network's reference epoch."""

    __tablename__ = "station_summaries"
    network_id: Mapped[str] = mapped_column(String(32), _network_key(), primary_key=True)
    station: Mapped[str] = mapped_column(String(64), primary_key=True)
    latest_key: Mapped[int] = mapped_column(BigInteger)
    latest_state: Mapped[str] = mapped_column(String(16), server_default="ok")
    count: Mapped[int] = mapped_column(Integer)
    t_min: Mapped[float] = mapped_column(Float)
    t_max: Mapped[float] = mapped_column(Float)
    sums: Mapped[list[float]] = mapped_column(JSON)
    # {"level": held level, "raw": [[epoch, raw state], ...]} of the last m epochs with a level
    window: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)


class ReferenceModelRow(Base):
    """A network's fitted reference model (``geodesy.monitoring.ReferenceModel.as_dict``)."""

    __tablename__ = "reference_models"
    network_id: Mapped[str] = mapped_column(String(32), _network_key(), primary_key=True)
    fitted_key: Mapped[int] = mapped_column(BigInteger)  # the epoch whose arrival fitted it
    model: Mapped[dict[str, Any]] = mapped_column(JSON)
    created: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=now)


class Alert(Base):
    """A station's change of state at an epoch."""

    __tablename__ = "alerts"
    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    network_id: Mapped[str] = mapped_column(String(32), _network_key(), index=True)
    station: Mapped[str] = mapped_column(String(64))
    epoch: Mapped[float] = mapped_column(Float)
    state: Mapped[str] = mapped_column(String(16))
    previous_state: Mapped[str] = mapped_column(String(16))
    run_start_epoch: Mapped[float | None] = mapped_column(Float, nullable=True)
    displacement_mm: Mapped[list[float]] = mapped_column(JSON)
    created: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=now)
    # webhook: "none" (no URL), "pending", "delivered" or "failed" after its attempts
    delivery: Mapped[str] = mapped_column(String(16), default="none")
    delivery_attempts: Mapped[int] = mapped_column(Integer, default=0)
    delivery_error: Mapped[str | None] = mapped_column(String(300), nullable=True)


class Database:
    """The engine, a session factory, and the schema at the newest migration."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.sqlite = url.startswith("sqlite")
        kwargs: dict[str, Any] = {"pool_pre_ping": not self.sqlite}
        if self.sqlite:
            # isolation_level=None: the driver issues no BEGIN of its own; _begin_immediate does
            kwargs["connect_args"] = {"check_same_thread": False, "isolation_level": None}
        self.engine: Engine = create_engine(url, **kwargs)
        if self.sqlite:
            event.listen(self.engine, "connect", _sqlite_pragmas)
            event.listen(self.engine, "begin", _begin_immediate)
        self.session = sessionmaker(self.engine, expire_on_commit=False)

    def write(self, work: Callable[[Session], T]) -> T:
        """Run ``work`` in one transaction, retried while SQLite reports the file locked."""
        for attempt in range(LOCKED_RETRIES):
            try:
                with self.session.begin() as s:
                    return work(s)
            except OperationalError as err:
                if not (self.sqlite and "locked" in str(err)) or attempt == LOCKED_RETRIES - 1:
                    raise
                time.sleep(0.05 * 2**attempt)
        raise AssertionError("unreachable")  # pragma: no cover

    def upgrade(self) -> None:
        """Bring the schema to the newest migration (every process may call it at start).

        On SQLite the migration runs with ``PRAGMA foreign_keys`` off: its batch mode
        rebuilds a table by copying, dropping and renaming it, and a drop with the keys on
        would cascade to the rows of the tables that refer to it. The pragma applies
        outside a transaction only, so it is set on the driver's connection before any.
        """
        with self.exclusive() as conn:
            if self.sqlite:
                _foreign_keys(conn, on=False)
            try:
                _stamp_unversioned(conn)
                cfg = Config()
                cfg.set_main_option("script_location", str(MIGRATIONS))
                cfg.attributes["connection"] = conn
                command.upgrade(cfg, "head")
                conn.commit()
            finally:
                if self.sqlite:
                    conn.rollback()
                    _foreign_keys(conn, on=True)

    def revision(self) -> str | None:
        """The schema's migration revision (``None`` for an empty database)."""
        with self.engine.connect() as conn:
            return MigrationContext.configure(conn).get_current_revision()

    def ping(self) -> None:
        with self.engine.connect() as conn:
            conn.execute(text("SELECT 1"))

    def active_jobs(self, kinds: Sequence[str]) -> int:
        """Jobs of ``kinds`` queued or running."""
        with self.session() as s:
            count = s.scalar(
                select(func.count())
                .select_from(Job)
                .where(Job.state.in_(("queued", "running")), Job.kind.in_(kinds))
            )
        return int(count or 0)

    @contextmanager
    def exclusive(self) -> Iterator[Connection]:
        """A connection held by one process at a time (start-up work: migrations, samples).

        A file lock beside the SQLite file; a session advisory lock on PostgreSQL.
        """
        with self.engine.connect() as conn:
            if self.sqlite:
                database = self.engine.url.database
                if not database or database == ":memory:":
                    yield conn
                    return
                with Path(f"{database}.lock").open("w") as fh:
                    fcntl.flock(fh, fcntl.LOCK_EX)
                    try:
                        yield conn
                    finally:
                        fcntl.flock(fh, fcntl.LOCK_UN)
                return
            conn.execute(text("SELECT pg_advisory_lock(:k)"), {"k": ADVISORY_LOCK_KEY})
            conn.commit()
            try:
                yield conn
            finally:
                conn.rollback()
                conn.execute(text("SELECT pg_advisory_unlock(:k)"), {"k": ADVISORY_LOCK_KEY})
                conn.commit()


SQLITE_CACHE_KIB = 16384


def _sqlite_pragmas(dbapi_connection: Any, _record: Any) -> None:
    cursor = dbapi_connection.cursor()
    cursor.execute("PRAGMA journal_mode=WAL")
    cursor.execute(f"PRAGMA busy_timeout={SQLITE_BUSY_TIMEOUT_MS}")
    cursor.execute("PRAGMA synchronous=NORMAL")
    cursor.execute("PRAGMA foreign_keys=ON")  # SQLite checks foreign keys only when asked
    # a page cache of 16 MiB (default 2 MiB) per connection, filled as pages are read: a
    # decade of daily epochs of 50 stations is 50 MB, and the station rows of a series
    # are spread over it (3,650 rows: 10 -> 7 ms)
    cursor.execute(f"PRAGMA cache_size=-{SQLITE_CACHE_KIB}")
    cursor.close()


def _foreign_keys(conn: Connection, *, on: bool) -> None:
    """Set SQLite's ``PRAGMA foreign_keys`` of ``conn`` (outside a transaction)."""
    raw = conn.connection.driver_connection
    assert raw is not None
    raw.execute(f"PRAGMA foreign_keys={'ON' if on else 'OFF'}")


def _begin_immediate(conn: Connection) -> None:
    conn.exec_driver_sql("BEGIN IMMEDIATE")


def _stamp_unversioned(conn: Connection) -> None:
    """A database made by the pre-migration ``create_all`` is taken as revision 0001."""
    tables = set(inspect(conn).get_table_names())
    if "datasets" in tables and "alembic_version" not in tables:
        cfg = Config()
        cfg.set_main_option("script_location", str(MIGRATIONS))
        cfg.attributes["connection"] = conn
        command.stamp(cfg, "0001")
        log.info("database without migration history stamped at revision 0001")
