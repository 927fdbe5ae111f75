"""The local job backend (the embedded default): one machine, worker processes of our own.

It accepts grasp jobs (after :func:`~service.jobs.spec.check_grasp`), persists them in the
:class:`JobStore` before answering, keeps a bounded FIFO queue, hands jobs to the worker pool,
and turns the pool's events into job states: queued -> running -> succeeded | failed | cancelled.
A job whose worker dies is started again once (``max_attempts`` 2) and then failed with the
reason. Everything runs on the event loop's thread, so no locks.
"""

from __future__ import annotations

import asyncio
import logging
import secrets
import time
from collections import deque
from collections.abc import AsyncIterator
from dataclasses import dataclass, field

from ...errors import JobNotFound, NotReady, QueueFull
from ...settings import Settings
from ..base import (
    DEFAULT_JOB_S,
    TERMINAL,
    BackendStats,
    JobState,
    JobView,
    cancelled_error,
    retry_after_s,
    view_progress,
    worker_lost_error,
)
from ..spec import GraspSpec, ReturnOptions
from .pool import WorkerPool
from .store import JobStore, StoredJob

log = logging.getLogger("graingrasp.jobs")


@dataclass
class _Live:
    """A job that is queued or running (or just ended and has watchers)."""

    stored: StoredJob
    returns: ReturnOptions
    progress: tuple[int, int] | None = None
    cancel_requested: bool = False
    watchers: list[asyncio.Queue] = field(default_factory=list)


class LocalBackend:
    """The job backend of one machine (see the module's docstring); the pool reports to it."""

    def __init__(self, settings: Settings, store: JobStore | None = None, metrics=None):
        self.settings = settings
        self.store = store or JobStore(settings.job_store)
        self.metrics = metrics
        self.pool = WorkerPool(settings, self)
        self._live: dict[str, _Live] = {}
        self._queue: deque[str] = deque()
        self._durations: deque[float] = deque(maxlen=20)
        self._ready = False
        self._sweeper: asyncio.Task | None = None

    # --- life cycle ---
    async def start(self) -> None:
        """Re-queue what a previous run left unfinished, start the workers, sweep expired results."""
        recovered = 0
        for job in self.store.unfinished():
            if job.state == JobState.RUNNING:
                # The service stopped under it, not the job's fault: that start does not count.
                job.attempts = max(0, job.attempts - 1)
                self.store.requeued(job.id, job.attempts)
                job.state, job.started = JobState.QUEUED, None
            self._live[job.id] = _Live(job, GraspSpec.returns_from(job.options))
            self._queue.append(job.id)
            recovered += 1
        if recovered:
            log.info("re-queued %d unfinished job(s) from %s", recovered, self.store.path)
        await self.pool.start()
        self._ready = True
        self._sweeper = asyncio.create_task(self._sweep_forever())
        self._pump()

    async def stop(self) -> None:
        self._ready = False
        if self._sweeper is not None:
            self._sweeper.cancel()
        await self.pool.stop()
        self.store.close()

    @property
    def ready(self) -> bool:
        return self._ready and self.pool.alive > 0

    # --- operations ---
    async def submit(self, spec: GraspSpec, owner: str | None = None) -> JobView:
        """Accept a checked spec: persisted before this returns. QueueFull beyond the queue depth."""
        if not self._ready:
            raise NotReady("the service is starting or stopping; retry shortly")
        if len(self._queue) >= self.settings.queue_depth:
            if self.metrics:
                self.metrics.rejected.inc()
            raise QueueFull(self.settings.queue_depth, self.retry_after_s())
        per_key = self.settings.max_queued_per_key
        if (
            owner is not None
            and per_key
            and sum(1 for j in self._queue if self._live[j].stored.owner == owner) >= per_key
        ):
            if self.metrics:
                self.metrics.rejected.inc()
            raise QueueFull(per_key, self.retry_after_s(), per_key=True)
        points, cmap = spec.arrays()
        job = StoredJob(
            id=secrets.token_hex(8),
            kind="grasp",
            state=JobState.QUEUED,
            options=spec.options_json(),
            points=points,
            contact_map=cmap,
            owner=owner,
            created=time.time(),
        )
        self.store.add(job)
        self._live[job.id] = _Live(job, spec.returns)
        self._queue.append(job.id)
        log.info("job accepted", extra={"job_id": job.id, "points": len(spec.points), "samples": spec.n_samples})
        self._pump()
        return self._get(job.id)

    async def get(self, job_id: str, owner: str | None = None) -> JobView:
        """The job now. With ``owner`` (API keys on), another key's job is not found either."""
        return self._get(job_id, owner)

    def _get(self, job_id: str, owner: str | None = None) -> JobView:
        live = self._live.get(job_id)
        stored = live.stored if live is not None else self.store.get(job_id)
        if stored is None or (owner is not None and stored.owner is not None and stored.owner != owner):
            raise JobNotFound(job_id, self.settings.result_ttl_s)
        return self._view(stored, live)

    async def cancel(self, job_id: str, owner: str | None = None) -> JobView:
        """Cancel a queued job at once, or ask its worker to stop a running one (the state becomes
        'cancelled' when it has; a job that finishes first keeps its result). Finished jobs are left
        as they are."""
        self._get(job_id, owner)
        live = self._live.get(job_id)
        if live is None or live.stored.state in TERMINAL:
            return self._get(job_id)
        live.cancel_requested = True
        if live.stored.state == JobState.QUEUED:
            self._queue.remove(job_id)
            self._finish(job_id, JobState.CANCELLED, error=cancelled_error("cancelled while queued"))
        else:
            self.pool.cancel(job_id)
            self._changed(live)
        return self._get(job_id)

    async def wait(self, job_id: str, timeout: float, owner: str | None = None) -> JobView:
        """The job once it has ended, or as it is after ``timeout`` seconds."""
        view = self._get(job_id, owner)
        if view.done or timeout <= 0:
            return view
        try:
            async with asyncio.timeout(timeout):
                async for view in self.watch(job_id):
                    if view.done:
                        break
        except TimeoutError:
            pass
        return self._get(job_id)

    async def watch(self, job_id: str, owner: str | None = None) -> AsyncIterator[JobView]:
        """Yield the job now and on every change (progress included) until it has ended; the last
        view yielded is always the ended job."""
        view = self._get(job_id, owner)
        live = self._live.get(job_id)
        if live is None:  # ended (only the store has it)
            yield view
            return
        q: asyncio.Queue = asyncio.Queue()
        # Registered before the first yield, so an end while the caller handles that view is seen.
        live.watchers.append(q)
        try:
            yield view
            while not view.done:
                await q.get()
                while not q.empty():
                    q.get_nowait()
                view = self._get(job_id)
                yield view
        finally:
            if q in live.watchers:
                live.watchers.remove(q)

    # --- figures ---
    async def stats(self) -> BackendStats:
        return BackendStats(
            queue_depth=len(self._queue),
            running=sum(1 for v in self._live.values() if v.stored.state == JobState.RUNNING),
            jobs=self.store.counts(),
            workers_alive=self.pool.alive,
            worker_restarts=self.pool.restarts,
        )

    async def is_ready(self) -> bool:
        return self.ready

    def retry_after_s(self) -> int:
        """Seconds until a queue slot is likely free: recent job time x jobs ahead / workers."""
        per_job = sorted(self._durations)[len(self._durations) // 2] if self._durations else DEFAULT_JOB_S
        return retry_after_s(per_job, len(self._queue) - self.settings.queue_depth + 1, self.settings.workers)

    # --- pool events ---
    def on_idle(self) -> None:
        self._pump()

    def on_progress(self, job_id: str, done: int, total: int) -> None:
        live = self._live.get(job_id)
        if live is not None:
            live.progress = (done, total)
            self._changed(live)

    def on_result(self, job_id: str, result: dict) -> None:
        live = self._live.get(job_id)
        if live is not None and live.stored.started is not None:
            result.setdefault("timings", {})["queued_s"] = live.stored.started - live.stored.created
        self._finish(job_id, JobState.SUCCEEDED, result=result)

    def on_failed(self, job_id: str, error: dict) -> None:
        self._finish(job_id, JobState.FAILED, error=error)

    def on_cancelled(self, job_id: str, reason: str) -> None:
        self._finish(job_id, JobState.CANCELLED, error=cancelled_error(reason))

    def on_lost(self, job_id: str, detail: str) -> None:
        """Its worker died: run it again if attempts are left, else fail it saying why."""
        live = self._live.get(job_id)
        if live is None:
            return
        job = live.stored
        if job.attempts < self.settings.max_attempts and not live.cancel_requested:
            log.warning(
                "%s; starting it again (attempt %d of %d)",
                detail,
                job.attempts + 1,
                self.settings.max_attempts,
                extra={"job_id": job_id},
            )
            job.state, job.started, live.progress = JobState.QUEUED, None, None
            self.store.requeued(job_id, job.attempts)
            self._queue.appendleft(job_id)
            self._changed(live)
            self._pump()
            return
        tries = f"{job.attempts} time(s)" if job.attempts > 1 else "once"
        self._finish(job_id, JobState.FAILED, error=worker_lost_error(f"{detail} (started {tries})"))

    # --- internals ---
    def _pump(self) -> None:
        while self._queue and self._ready and self.pool.idle:
            job_id = self._queue.popleft()
            live = self._live[job_id]
            job = live.stored
            job.attempts += 1
            job.state, job.started = JobState.RUNNING, time.time()
            self.store.started(job_id, job.started, job.attempts)
            self.pool.dispatch(job_id, (job.options, job.points, job.contact_map))
            log.info("job started", extra={"job_id": job_id, "attempt": job.attempts})
            self._changed(live)

    def _finish(self, job_id: str, state: str, result: dict | None = None, error: dict | None = None) -> None:
        live = self._live.get(job_id)
        if live is None or live.stored.state in TERMINAL:
            return
        job = live.stored
        job.state, job.finished, job.result, job.error = state, time.time(), result, error
        self.store.finished(job_id, state, job.finished, result, error)
        if state == JobState.SUCCEEDED and job.started is not None:
            self._durations.append(job.finished - job.started)
        if self.metrics:
            self.metrics.job_finished(state, None if job.started is None else job.finished - job.started)
        log.info("job %s", state, extra={"job_id": job_id, **({"error": error["detail"]} if error else {})})
        self._changed(live)
        # Watchers hold their own reference; the store has the rest.
        del self._live[job_id]

    def _changed(self, live: _Live) -> None:
        for q in live.watchers:
            q.put_nowait(None)

    def _view(self, job: StoredJob, live: _Live | None) -> JobView:
        returns = live.returns if live is not None else GraspSpec.returns_from(job.options)
        done = None if live is None or live.progress is None else live.progress[0]
        progress = view_progress(job.state, done, GraspSpec.total_iterations_from(job.options))
        return JobView(
            id=job.id,
            kind=job.kind,
            state=job.state,
            created=job.created,
            started=job.started,
            finished=job.finished,
            attempts=job.attempts,
            progress=progress,
            cancel_requested=job.state == JobState.CANCELLED or (live is not None and live.cancel_requested),
            returns=returns,
            result=job.result,
            error=job.error,
        )

    async def _sweep_forever(self) -> None:
        period = min(60.0, self.settings.result_ttl_s / 4)
        while True:
            gone = self.store.expire(time.time() - self.settings.result_ttl_s)
            if gone:
                log.info("expired %d finished job(s)", len(gone))
            await asyncio.sleep(period)
