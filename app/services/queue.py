"""A durable job queue in the database: jobs are rows that workers claim under a lease.

Every service process runs a few worker threads. A worker claims the oldest job that is
queued, or running under a lease that ran out (its worker died), marks it running
under its own id and renews the lease while it works (a heartbeat thread, and every
progress report). A job is run from its stored payload, so it can run again
anywhere; after ``max_attempts`` claims it is failed with the reason. Starting a
process touches nothing that a live worker holds. Claims use ``FOR UPDATE SKIP
LOCKED`` on PostgreSQL; on SQLite the claim transaction holds the write lock
(``BEGIN IMMEDIATE``), which serialises claims the same way.
"""

from __future__ import annotations

import datetime as dt
import logging
import math
import os
import socket
import threading
import time
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from sqlalchemy import and_, or_, select, update
from sqlalchemy.orm import Session

from app.db import Database, Job, now
from app.errors import problem_of
from app.services.errors import InternalError, JobInterruptedError

log = logging.getLogger("geodesy.jobs")
PROGRESS_EVERY_S = 0.5
Progress = Callable[[float], None]
JobFunction = Callable[[str, dict[str, Any], Progress], str]
"""``(job id, payload, progress) -> result id``; must be idempotent (it may run twice)."""


class LeaseLostError(Exception):
    """This worker's lease on a job ran out and another worker took the job over."""


class JobFailedError(Exception):
    """A job function's expected failure: the problem document stored on the job."""

    def __init__(self, error: dict[str, Any]) -> None:
        super().__init__(error.get("detail", ""))
        self.error = error


@dataclass(frozen=True)
class Claimed:
    id: str
    kind: str
    payload: dict[str, Any]
    attempts: int


def worker_id() -> str:
    """``host:pid:random``: unique per process start."""
    return f"{socket.gethostname()[:32]}:{os.getpid()}:{uuid.uuid4().hex[:8]}"


class JobQueue:
    """Enqueue, claim, renew, finish: every state change is one short transaction."""

    def __init__(self, db: Database, *, lease_s: float, max_attempts: int) -> None:
        self.db, self.lease, self.max_attempts = db, dt.timedelta(seconds=lease_s), max_attempts

    def enqueue(self, kind: str, payload: dict[str, Any]) -> str:
        job_id = uuid.uuid4().hex
        self.db.write(
            lambda s: s.add(
                Job(id=job_id, kind=kind, state="queued", progress=0.0, payload=payload)
            )
        )
        log.info("job %s queued (%s)", job_id, kind)
        return job_id

    def claim(self, worker: str, kinds: Sequence[str]) -> Claimed | None:
        """The oldest claimable job of one of ``kinds``, now running under ``worker``'s lease
        (or None)."""
        while True:
            outcome = self.db.write(lambda s: self._claim_one(s, worker, kinds))
            if not isinstance(outcome, str):  # "retry": an exhausted job was failed; again
                return outcome

    def _claim_one(self, s: Session, worker: str, kinds: Sequence[str]) -> Claimed | str | None:
        t = now()
        expired = or_(Job.lease_expires.is_(None), Job.lease_expires < t)
        claimable = or_(Job.state == "queued", and_(Job.state == "running", expired))
        job = s.scalars(
            select(Job)
            .where(claimable, Job.kind.in_(kinds))
            .order_by(Job.created)
            .limit(1)
            .with_for_update(skip_locked=True)
        ).first()
        if job is None:
            return None
        reason = None
        if job.payload is None:  # a job of the time before the queue kept payloads
            reason = "the server stopped while the job ran, and the job cannot be re-run"
        elif job.state == "running" and (job.attempts or 0) >= self.max_attempts:
            reason = (
                f"the worker running this job stopped {job.attempts} times; "
                "it was not retried again"
            )
        if reason is not None:
            job.state, job.updated, job.worker = "failed", t, None
            job.error = problem_of(JobInterruptedError(reason))
            log.warning("job %s failed: %s", job.id, reason)
            return "retry"
        if job.state == "running":
            log.warning("job %s: the lease of %s ran out; claimed again", job.id, job.worker)
        job.state, job.worker, job.updated = "running", worker, t
        job.attempts = (job.attempts or 0) + 1
        job.lease_expires = t + self.lease
        return Claimed(job.id, job.kind, dict(job.payload or {}), job.attempts)

    def _mine(self, job_id: str, worker: str, **values: Any) -> bool:
        """Update a job this worker holds; False when the lease was lost."""
        stmt = (
            update(Job)
            .where(Job.id == job_id, Job.worker == worker, Job.state == "running")
            .values(updated=now(), **values)
        )
        return bool(self.db.write(lambda s: s.execute(stmt).rowcount))  # type: ignore[attr-defined]

    def progress(self, job_id: str, worker: str, fraction: float) -> None:
        if not self._mine(
            job_id, worker, progress=float(fraction), lease_expires=now() + self.lease
        ):
            raise LeaseLostError(job_id)

    def renew(self, worker: str) -> None:
        """Extend the leases of every job ``worker`` runs (the heartbeat)."""
        stmt = (
            update(Job)
            .where(Job.worker == worker, Job.state == "running")
            .values(lease_expires=now() + self.lease)
        )
        self.db.write(lambda s: s.execute(stmt))

    def succeed(self, job_id: str, worker: str, result_id: str) -> None:
        if self._mine(job_id, worker, state="succeeded", progress=1.0, result_id=result_id):
            log.info("job %s succeeded", job_id)

    def fail(self, job_id: str, worker: str, error: dict[str, Any]) -> None:
        if self._mine(job_id, worker, state="failed", error=error):
            log.info("job %s failed: %s", job_id, error.get("title"))


class Workers:
    """The worker threads of one process for some kinds of job (those of ``functions``),
    and their heartbeat."""

    def __init__(
        self,
        queue: JobQueue,
        functions: dict[str, JobFunction],
        *,
        threads: int,
        poll_s: float,
    ) -> None:
        self.queue, self.functions, self.poll_s = queue, functions, poll_s
        self.id = worker_id()
        self.threads = threads
        self.kinds = tuple(functions)
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._threads: list[threading.Thread] = []

    def start(self) -> None:
        """Start the worker threads and the heartbeat (again after :meth:`stop`)."""
        if any(t.is_alive() for t in self._threads):
            return
        self._stop.clear()
        self._threads = [
            threading.Thread(target=self._loop, name=f"{self.kinds[0]}-{k}", daemon=True)
            for k in range(self.threads)
        ]
        lease = threading.Thread(target=self._beat, name=f"{self.kinds[0]}-lease", daemon=True)
        self._threads.append(lease)
        for t in self._threads:
            t.start()
        log.info(
            "workers started for %s: %s (%d threads)", ", ".join(self.kinds), self.id, self.threads
        )

    def wake(self) -> None:
        """A job was queued here: look now rather than at the next poll."""
        self._wake.set()

    def stop(self, timeout_s: float = 30.0) -> None:
        """Let running jobs finish (up to ``timeout_s`` in all, s); the threads are daemons,
        so the process ends without the others, and their jobs are claimed again once their
        leases run out."""
        self._stop.set()
        self._wake.set()
        deadline = time.monotonic() + timeout_s
        for t in self._threads:
            t.join(max(0.0, deadline - time.monotonic()))

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                job = self.queue.claim(self.id, self.kinds)
            except Exception:
                log.exception("claiming a job failed")
                job = None
            if job is None:
                self._wake.wait(self.poll_s)
                self._wake.clear()
                continue
            self._run(job)

    def _run(self, job: Claimed) -> None:
        log.info("job %s running (%s, attempt %d) on %s", job.id, job.kind, job.attempts, self.id)
        try:
            result_id = self.functions[job.kind](job.id, job.payload, self._reporter(job.id))
        except LeaseLostError:
            log.warning("job %s: lease lost, another worker has it", job.id)
        except JobFailedError as err:
            self.queue.fail(job.id, self.id, err.error)
        except Exception:
            log.exception("job %s raised", job.id)
            self.queue.fail(job.id, self.id, problem_of(InternalError("internal error")))
        else:
            self.queue.succeed(job.id, self.id, result_id)

    def _reporter(self, job_id: str) -> Progress:
        """Progress reports written at most every PROGRESS_EVERY_S (one row update each)."""
        last = -math.inf

        def report(fraction: float) -> None:
            nonlocal last
            t = time.monotonic()
            if t - last >= PROGRESS_EVERY_S:
                last = t
                self.queue.progress(job_id, self.id, fraction)

        return report

    def _beat(self) -> None:
        interval = self.queue.lease.total_seconds() / 3
        while not self._stop.wait(interval):
            try:
                self.queue.renew(self.id)
            except Exception:
                log.exception("renewing the job leases failed")
