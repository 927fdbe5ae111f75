"""What a job backend is, whichever runs the jobs: the local worker pool (one machine, the
default) or Celery workers on a Redis broker (many machines). Both HTTP and gRPC program against
:class:`JobBackend`; :func:`service.runtime.make_backend` picks one from the settings."""

from __future__ import annotations

from collections.abc import AsyncIterator
from dataclasses import dataclass
from typing import Protocol

from ..settings import Settings
from .spec import GraspSpec, ReturnOptions
from .store import TERMINAL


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
