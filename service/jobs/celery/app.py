"""The Celery application: its configuration, the grasp task, and what each worker process loads.

Worker processes are forked by Celery's prefork pool from a parent that has imported torch but
run no torch op (torch thread pools don't survive a fork); each loads the models once, after the
fork, in ``worker_process_init``, with its share of torch threads.

The task's message carries only the job id: the request (cloud, options) is in the job's Redis
record, which the task claims atomically (see :mod:`.records`). A job is acknowledged after it
ran (acks_late) and re-queued when its process dies (reject_on_worker_lost); the claim counts
attempts, so a job that kills its worker is failed after ``max_attempts`` instead of looping.
"""

from __future__ import annotations

import json
import logging
import os
import socket
import threading
import time

from celery import Celery, signals
from celery.exceptions import SoftTimeLimitExceeded

from ...settings import Settings
from ..spec import GraspSpec
from .records import CLAIM, FINISH, HEARTBEAT_TTL_S, Keys, decode

log = logging.getLogger("graingrasp.celery")

TASK_NAME = "graingrasp.grasp"
QUEUE = "graingrasp"
#: How long after the soft limit (JobTimeout) the hard limit kills a process that did not stop.
HARD_LIMIT_GRACE_S = 30.0
PROGRESS_EVERY_S = 0.25
#: How long a worker retries recording a job's end while Redis does not answer.
FINISH_RETRY_S = 60.0
#: Below the 30 s a container orchestrator usually waits between SIGTERM and SIGKILL.
SOFT_SHUTDOWN_S = 20.0


def celery_app(settings: Settings) -> Celery:
    """The app for both sides: the API publishes with it, ``graingrasp worker`` runs it."""
    app = Celery("graingrasp", broker=settings.broker_url, backend=settings.broker_url, set_as_current=False)
    hard = settings.job_timeout_s + HARD_LIMIT_GRACE_S
    # Unacknowledged messages come back after the visibility timeout: it must outlast any job.
    transport = {"visibility_timeout": int(hard + 300)}
    app.conf.update(
        task_default_queue=QUEUE,
        task_acks_late=True,
        task_reject_on_worker_lost=True,
        task_track_started=True,
        task_soft_time_limit=settings.job_timeout_s,
        task_time_limit=hard,
        worker_prefetch_multiplier=1,
        worker_max_tasks_per_child=settings.worker_max_jobs,
        # On a cold shutdown (SIGQUIT; SIGTERM too under `graingrasp worker`) running jobs get this
        # long to finish, then are stopped and their messages go back to the queue.
        worker_soft_shutdown_timeout=SOFT_SHUTDOWN_S,
        # Loading torch and the models takes seconds; the default 4 s would kill slow starts.
        worker_proc_alive_timeout=120,
        worker_hijack_root_logger=False,
        broker_transport_options=transport,
        result_backend_transport_options=transport,
        result_expires=int(settings.result_ttl_s),
        broker_connection_retry_on_startup=True,
        task_serializer="json",
        accept_content=["json"],
    )
    _register(app, settings)
    return app


class _WorkerState:
    """What one worker process holds: its settings, Redis, keys and the loaded pipeline."""

    settings: Settings | None = None
    redis = None
    keys: Keys | None = None
    pipeline = None
    scripts: dict = {}


_state = _WorkerState()


def _register(app: Celery, settings: Settings) -> None:
    @app.task(name=TASK_NAME, bind=True, acks_late=True, reject_on_worker_lost=True)
    def grasp(self, job_id: str) -> dict:
        return run_task(self, job_id)

    @signals.worker_process_init.connect(weak=False)
    def _init(**_):
        load_worker(settings)

    @signals.worker_process_shutdown.connect(weak=False)
    def _shutdown(**_):
        if _state.redis is not None:
            _state.redis.delete(_state.keys.worker(_this_process()))


def load_worker(settings: Settings) -> None:
    """In a freshly forked worker process: torch threads, the models, Redis, the heartbeat."""
    import redis
    import torch

    from ...learned import load_pipeline

    torch.set_num_threads(settings.torch_threads)
    _state.settings = settings
    _state.redis = redis.Redis.from_url(settings.broker_url)
    _state.keys = Keys(settings.redis_prefix)
    _state.scripts = {n: _state.redis.register_script(s) for n, s in (("claim", CLAIM), ("finish", FINISH))}
    _state.pipeline = load_pipeline(settings)
    key = _state.keys.worker(_this_process())

    def beat():
        while True:
            try:
                _state.redis.set(key, "1", ex=HEARTBEAT_TTL_S)
            except Exception as exc:  # Redis away for a moment: the next beat tries again
                log.warning("heartbeat failed: %s", exc)
            time.sleep(HEARTBEAT_TTL_S / 3)

    threading.Thread(target=beat, name="graingrasp-heartbeat", daemon=True).start()
    log.info("worker process ready", extra={"worker_pid": os.getpid(), "threads": settings.torch_threads})


def _this_process() -> str:
    """This worker process as job records and heartbeats name it: host:pid."""
    return f"{socket.gethostname()}:{os.getpid()}"


def worker_alive(worker: str) -> bool:
    """Whether the process a record names (host:pid) still runs: on this host its pid says so at
    once (a killed process's heartbeat outlives it by up to its TTL), elsewhere its heartbeat."""
    host, _, pid = worker.rpartition(":")
    if host == socket.gethostname() and pid.isdigit():
        if int(pid) == os.getpid():
            return False  # a record naming this process is from an earlier life of its pid
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            return False
        except PermissionError:
            return True
        return True
    return bool(_state.redis.exists(_state.keys.worker(worker)))


def _finish(job_id: str, state: str, field: str, value: dict) -> bool:
    """Record how the job ended. Redis away for a moment must not strand a finished job as
    'running': the write is retried for FINISH_RETRY_S, then the error goes to Celery."""
    import redis

    k, s = _state.keys, _state.settings
    deadline = time.monotonic() + FINISH_RETRY_S
    pause = 0.25
    while True:
        try:
            done = _state.scripts["finish"](
                keys=[k.job(job_id), k.queued, k.running, k.finished],
                args=[job_id, state, time.time(), s.result_ttl_s, field, json.dumps(value)],
            )
            break
        except (redis.ConnectionError, redis.TimeoutError) as exc:
            if time.monotonic() > deadline:
                raise
            log.warning("could not record the job's end (%s); retrying", exc, extra={"job_id": job_id})
            time.sleep(pause)
            pause = min(2 * pause, 2.0)
    if done:
        log.info("job %s", state, extra={"job_id": job_id, **({"error": value["detail"]} if field == "error" else {})})
    return bool(done)


def run_task(task, job_id: str) -> dict:
    """Claim the job, run it, record how it ended. Returns a small summary for Celery's backend."""
    import redis

    from ..base import JobState, cancelled_error, error_body, timeout_error, worker_lost_error
    from ..execute import StopJob, run_grasp_job

    k, s, r = _state.keys, _state.settings, _state.redis
    named = (r.hget(k.job(job_id), "worker") or b"").decode()
    verdict, attempts = _state.scripts["claim"](
        keys=[k.job(job_id), k.queued, k.running, k.redeliveries],
        args=[
            job_id,
            time.time(),
            s.max_attempts,
            s.job_timeout_s + HARD_LIMIT_GRACE_S,
            _this_process(),
            named,
            "1" if named and worker_alive(named) else "0",
        ],
    )
    verdict = verdict.decode() if isinstance(verdict, bytes) else verdict
    if verdict == "skip":
        return {"state": "skipped"}
    if verdict == "exhausted":
        detail = f"its worker process died while running it (started {attempts} time(s))"
        _finish(job_id, JobState.FAILED, "error", worker_lost_error(detail))
        return {"state": "failed"}
    if verdict == "overdue":
        _finish(job_id, JobState.FAILED, "error", timeout_error(s.job_timeout_s))
        return {"state": "failed"}
    if attempts > 1:
        log.warning(
            "job re-delivered after its worker died; attempt %d of %d",
            attempts,
            s.max_attempts,
            extra={"job_id": job_id},
        )
    log.info("job started", extra={"job_id": job_id, "attempt": attempts})
    rec = decode(r.hgetall(k.job(job_id)))
    last, missed = [0.0], [0]

    def progress(done: int, total: int) -> None:
        t = time.monotonic()
        if t - last[0] < PROGRESS_EVERY_S and done != total:
            return
        last[0] = t
        try:
            pipe = r.pipeline()
            pipe.hset(k.job(job_id), mapping={"progress_done": done, "progress_total": total})
            pipe.hget(k.job(job_id), "cancel")
            _, cancel = pipe.execute()
            task.update_state(state="PROGRESS", meta={"current": done, "total": total})
        except redis.RedisError as exc:
            # Redis away for a moment: the job goes on; progress and the cancel check resume after.
            if not missed[0]:
                log.warning("progress not recorded (%s); the job goes on", exc, extra={"job_id": job_id})
            missed[0] += 1
            return
        if cancel:
            raise StopJob("cancelled")

    try:
        spec = GraspSpec.from_stored(rec["options"], rec["points"], rec.get("contact_map"))
        result = run_grasp_job(_state.pipeline, spec, progress)
    except StopJob as c:
        _finish(job_id, JobState.CANCELLED, "error", cancelled_error(c.reason))
        return {"state": "cancelled"}
    except SoftTimeLimitExceeded:
        _finish(job_id, JobState.FAILED, "error", timeout_error(s.job_timeout_s))
        return {"state": "failed"}
    except Exception as exc:
        if not hasattr(exc, "field"):
            log.exception("job raised", extra={"job_id": job_id})
        _finish(job_id, JobState.FAILED, "error", error_body(exc))
        return {"state": "failed"}
    started = rec.get("started") or time.time()
    result.setdefault("timings", {})["queued_s"] = started - rec["created"]
    _finish(job_id, JobState.SUCCEEDED, "result", result)
    return {"state": "succeeded"}
