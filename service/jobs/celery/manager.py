"""The Celery job backend, API side: jobs recorded in Redis and run by ``graingrasp worker``s.

The API holds no job state of its own: any number of replicas behind a load balancer see the
same jobs. Accepting a job writes its record (under the queue bound, atomically) and then
publishes a Celery message carrying its id; a record whose message did not go out (the broker
refused it, or the replica died in between) is published again by a sweep that every replica
runs, and a worker that gets a job twice runs it once (the claim in :mod:`.records`).
"""

from __future__ import annotations

import asyncio
import functools
import json
import logging
import secrets
import time
from collections.abc import AsyncIterator

from redis.exceptions import RedisError

from ...errors import JobNotFound, NotReady, QueueFull, StartupError
from ...settings import Settings
from ..base import (
    DEFAULT_JOB_S,
    STATES,
    TERMINAL,
    BackendStats,
    JobState,
    JobView,
    cancelled_error,
    retry_after_s,
    view_progress,
)
from ..spec import GraspSpec
from .app import TASK_NAME, celery_app
from .records import ACCEPT, CANCEL, FIELDS, Keys, decode

log = logging.getLogger("graingrasp.jobs")

POLL_S = 0.1
#: A record still unpublished after this long is published again.
REPUBLISH_AFTER_S = 15.0
#: A running job whose worker is gone is published again at most this often (no worker may be up).
REAP_EVERY_S = 60.0


def _broker_down(exc: Exception) -> NotReady:
    return NotReady(f"the broker is not reachable ({type(exc).__name__}); retry shortly")


def _needs_broker(method):
    """Redis unreachable is the service's trouble, not the caller's: 503 (NotReady), never 500."""

    @functools.wraps(method)
    async def wrapped(*args, **kwargs):
        try:
            return await method(*args, **kwargs)
        except (RedisError, OSError) as exc:
            raise _broker_down(exc) from None

    return wrapped


class CeleryBackend:
    def __init__(self, settings: Settings, metrics=None):
        self.settings = settings
        self.metrics = metrics
        self.keys = Keys(settings.redis_prefix)
        self.app = celery_app(settings)
        self._redis = None
        self._sweeper: asyncio.Task | None = None

    # --- life cycle ---
    async def start(self) -> None:
        import redis.asyncio as aioredis

        self._redis = aioredis.Redis.from_url(self.settings.broker_url)
        try:
            await self._redis.ping()
        except Exception as exc:
            raise StartupError(f"the broker {self.settings.broker_url} is not reachable ({exc})") from None
        self._accept = self._redis.register_script(ACCEPT)
        self._cancel = self._redis.register_script(CANCEL)
        self._sweeper = asyncio.create_task(self._sweep_forever())

    async def stop(self) -> None:
        if self._sweeper is not None:
            self._sweeper.cancel()
        if self._redis is not None:
            await self._redis.aclose()

    async def is_ready(self) -> bool:
        try:
            await self._redis.ping()
            return (await self._workers_alive()) > 0
        except Exception:
            return False

    # --- operations ---
    async def submit(self, spec: GraspSpec, owner: str | None = None) -> JobView:
        job_id = secrets.token_hex(8)
        points, cmap = spec.arrays()
        now = time.time()
        fields = {
            "kind": "grasp",
            "state": JobState.QUEUED,
            "options": spec.options_json(),
            "points": points,
            "owner": owner or "",
            "created": now,
            "attempts": 0,
            "published": "0",
        }
        if cmap is not None:
            fields["contact_map"] = cmap
        flat = [x for kv in fields.items() for x in kv]
        try:
            ok = await self._accept(
                keys=[self.keys.job(job_id), self.keys.queued, f"{self.keys.queued}:{owner or ''}"],
                args=[self.settings.queue_depth, now, job_id, self.settings.max_queued_per_key if owner else 0, *flat],
            )
        except Exception as exc:
            raise _broker_down(exc) from None
        if ok != 1:
            if self.metrics:
                self.metrics.rejected.inc()
            if ok == -1:
                raise QueueFull(self.settings.max_queued_per_key, await self.retry_after_s(), per_key=True)
            raise QueueFull(self.settings.queue_depth, await self.retry_after_s())
        log.info("job accepted", extra={"job_id": job_id, "points": len(spec.points), "samples": spec.n_samples})
        await self._publish(job_id)
        return await self.get(job_id)

    @_needs_broker
    async def get(self, job_id: str, owner: str | None = None) -> JobView:
        raw = await self._redis.hmget(self.keys.job(job_id), *FIELDS, "result")
        rec = decode({k: v for k, v in zip((*FIELDS, "result"), raw, strict=True) if v is not None})
        if "state" not in rec or (owner is not None and rec.get("owner") not in ("", None, owner)):
            raise JobNotFound(job_id, self.settings.result_ttl_s)
        return _view(job_id, rec)

    @_needs_broker
    async def cancel(self, job_id: str, owner: str | None = None) -> JobView:
        await self.get(job_id, owner)
        err = json.dumps(cancelled_error("cancelled while queued"))
        outcome = await self._cancel(
            keys=[self.keys.job(job_id), self.keys.queued, self.keys.finished],
            args=[job_id, time.time(), self.settings.result_ttl_s, err],
        )
        if outcome in (JobState.CANCELLED.encode(), JobState.CANCELLED):
            # Workers drop a revoked message unseen; the claim would skip it anyway.
            await asyncio.to_thread(self.app.control.revoke, job_id)
            log.info("job cancelled", extra={"job_id": job_id})
        return await self.get(job_id)

    @_needs_broker
    async def wait(self, job_id: str, timeout: float, owner: str | None = None) -> JobView:
        view = await self.get(job_id, owner)
        deadline = time.monotonic() + timeout
        while not view.done and time.monotonic() < deadline:
            await asyncio.sleep(min(POLL_S, max(0.0, deadline - time.monotonic())))
            view = await self.get(job_id)
        return view

    async def watch(self, job_id: str, owner: str | None = None) -> AsyncIterator[JobView]:
        """The job now and whenever it changed at the last poll, ending with the ended job (get()
        turns a lost broker into NotReady)."""
        view = await self.get(job_id, owner)
        yield view
        while not view.done:
            await asyncio.sleep(POLL_S)
            new = await self.get(job_id)
            if new != view:
                view = new
                yield view

    # --- figures ---
    @_needs_broker
    async def stats(self) -> BackendStats:
        k = self.keys
        pipe = self._redis.pipeline()
        pipe.zcard(k.queued)
        pipe.scard(k.running)
        pipe.get(k.redeliveries)
        for s in TERMINAL:
            pipe.get(k.finished + s)
        queued, running, redeliveries, *ended = await pipe.execute()
        jobs = {JobState.QUEUED: int(queued), JobState.RUNNING: int(running)}
        jobs.update({s: int(n or 0) for s, n in zip(TERMINAL, ended, strict=True)})
        return BackendStats(
            queue_depth=int(queued),
            running=int(running),
            jobs={s: jobs[s] for s in STATES},
            workers_alive=await self._workers_alive(),
            worker_restarts=int(redeliveries or 0),
        )

    async def retry_after_s(self) -> int:
        """About one job time per worker for the first slot to free up (no history shared here)."""
        return retry_after_s(DEFAULT_JOB_S * self.settings.queue_depth / 4, 1, await self._workers_alive())

    # --- internals ---
    async def _workers_alive(self) -> int:
        n = 0
        async for _ in self._redis.scan_iter(match=self.keys.worker_pattern, count=200):
            n += 1
        return n

    async def _publish(self, job_id: str) -> None:
        try:
            await asyncio.to_thread(self.app.send_task, TASK_NAME, args=[job_id], task_id=job_id)
        except Exception as exc:
            # The record stands; the sweep publishes it again once the broker answers.
            log.warning("could not publish job (%s); the sweep will retry", exc, extra={"job_id": job_id})
            return
        await self._redis.hset(self.keys.job(job_id), "published", "1")

    async def _sweep_forever(self) -> None:
        while True:
            await asyncio.sleep(REPUBLISH_AFTER_S / 3)
            try:
                cutoff = time.time() - REPUBLISH_AFTER_S
                for raw in await self._redis.zrangebyscore(self.keys.queued, 0, cutoff):
                    job_id = raw.decode()
                    if await self._redis.hget(self.keys.job(job_id), "published") == b"0":
                        log.info("publishing a job again", extra={"job_id": job_id})
                        await self._publish(job_id)
                await self._reap()
            except Exception as exc:  # the broker is away: try again next round
                log.warning("republish sweep failed: %s", exc)

    async def _reap(self) -> None:
        """Publish again the running jobs whose worker's heartbeat has expired.

        A process SIGKILLed by itself is re-queued by Celery at once, but a whole worker gone (its
        host lost, its process group killed) leaves an unacknowledged message that Redis hands back
        only after the visibility timeout, beyond the job time limit. The claim counts the attempt
        and skips copies while a live worker runs the job, so replicas reaping at once is harmless."""
        now = time.time()
        for raw in await self._redis.smembers(self.keys.running):
            job_id = raw.decode()
            worker, reaped = await self._redis.hmget(self.keys.job(job_id), "worker", "reaped")
            if not worker or now - float(reaped or 0) < REAP_EVERY_S:
                continue
            if await self._redis.exists(self.keys.worker(worker.decode())):
                continue
            log.warning("its worker %s is gone: publishing the job again", worker.decode(), extra={"job_id": job_id})
            await self._redis.hset(self.keys.job(job_id), "reaped", now)
            await self._publish(job_id)


def _view(job_id: str, rec: dict) -> JobView:
    returns = GraspSpec.returns_from(rec["options"])
    state = rec["state"]
    progress = view_progress(state, rec.get("progress_done"), GraspSpec.total_iterations_from(rec["options"]))
    return JobView(
        id=job_id,
        kind=rec.get("kind", "grasp"),
        state=state,
        created=rec["created"],
        started=rec.get("started"),
        finished=rec.get("finished"),
        attempts=rec.get("attempts", 0),
        progress=progress,
        cancel_requested=rec.get("cancel") == "1",
        returns=returns,
        result=rec.get("result"),
        error=rec.get("error"),
    )
