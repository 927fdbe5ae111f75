"""What a job backend is, whichever runs the jobs: the local worker pool (one machine, the
default, :mod:`service.jobs.local`) or Celery workers on a Redis broker (many machines,
:mod:`service.jobs.celery`). Both HTTP and gRPC program against :class:`JobBackend`;
:func:`service.runtime.make_backend` picks one from the settings.

Both backends share the vocabulary here: the states a job goes through, the stored form of its
errors, how a view reports progress, and how long a rejected caller should wait.
"""

from __future__ import annotations

import math
from collections.abc import AsyncIterator
from dataclasses import dataclass
from enum import StrEnum
from typing import Protocol

from model.errors import GrainGraspError

from ..settings import Settings
from .spec import GraspSpec, ReturnOptions


class JobState(StrEnum):
    """queued -> running -> succeeded | failed | cancelled (a lost worker's job may go back to
    queued). The values are what the store, Redis and the API carry."""

    QUEUED = "queued"
    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    CANCELLED = "cancelled"


TERMINAL = (JobState.SUCCEEDED, JobState.FAILED, JobState.CANCELLED)
STATES = (JobState.QUEUED, JobState.RUNNING, *TERMINAL)
#: The job time a fresh backend assumes before it has finished any job.
DEFAULT_JOB_S = 15.0


def job_error(kind: str, detail: str, field: str | None = None) -> dict:
    """The stored form of a job's error: its type, a one-line detail, and the offending field."""
    return {"type": kind, "detail": detail, "field": field}


def error_body(exc: BaseException) -> dict:
    """The stored error of a job whose run raised ``exc``: our own errors keep their type and
    field, anything else is an InternalError naming the exception."""
    if isinstance(exc, GrainGraspError):
        return job_error(type(exc).__name__, str(exc), getattr(exc, "field", None))
    return job_error("InternalError", f"{type(exc).__name__}: {exc}")


def timeout_error(limit_s: float) -> dict:
    """The stored error of a job stopped for running past the job time limit."""
    return job_error("JobTimeout", f"the job ran longer than the limit of {limit_s:g} s")


def cancelled_error(reason: str) -> dict:
    """The stored error of a cancelled job (``reason``: why, e.g. "cancelled while queued")."""
    return job_error("Cancelled", reason)


def worker_lost_error(detail: str) -> dict:
    """The stored error of a job whose worker died once too often."""
    return job_error("WorkerLost", detail)


def view_progress(state: str, done: int | None, total: int) -> tuple[int, int] | None:
    """(done, total) DCoG iterations as a view reports them: all of them once succeeded, the
    worker's last report while running (None before the first), otherwise None."""
    if state == JobState.SUCCEEDED:
        return (total, total)
    if state == JobState.RUNNING and done is not None and total:
        return (done, total)
    return None


def retry_after_s(per_job_s: float, jobs_ahead: int, workers: int) -> int:
    """Seconds a rejected caller should wait for a queue slot: ``jobs_ahead`` jobs of
    ``per_job_s`` each shared by ``workers``, within 1 s .. 1 h."""
    return int(min(3600, max(1, math.ceil(per_job_s * max(1, jobs_ahead) / max(1, workers)))))


@dataclass(frozen=True)
class JobView:
    """A snapshot of one job. Times are Unix seconds; progress counts DCoG iterations over all
    samples; result and error are the stored dicts (see :mod:`service.jobs.execute`)."""

    id: str
    kind: str
    state: str
    created: float
    started: float | None
    finished: float | None
    attempts: int
    progress: tuple[int, int] | None
    cancel_requested: bool
    returns: ReturnOptions
    result: dict | None = None
    error: dict | None = None

    @property
    def done(self) -> bool:
        return self.state in TERMINAL


@dataclass(frozen=True)
class BackendStats:
    """queue_depth: jobs waiting for a worker; jobs: by state (for Celery, finished states count
    since the broker's data began); workers_alive: processes with models loaded."""

    queue_depth: int
    running: int
    jobs: dict[str, int]
    workers_alive: int
    worker_restarts: int


class JobBackend(Protocol):
    settings: Settings

    async def start(self) -> None: ...
    async def stop(self) -> None: ...
    async def is_ready(self) -> bool: ...
    async def submit(self, spec: GraspSpec, owner: str | None = None) -> JobView: ...
    async def get(self, job_id: str, owner: str | None = None) -> JobView: ...
    async def cancel(self, job_id: str, owner: str | None = None) -> JobView: ...
    async def wait(self, job_id: str, timeout: float, owner: str | None = None) -> JobView: ...
    def watch(self, job_id: str, owner: str | None = None) -> AsyncIterator[JobView]: ...
    async def stats(self) -> BackendStats: ...
