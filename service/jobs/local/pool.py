"""The local worker pool: N spawned processes, each with its own pipe, driven from the event loop.

Why not ``concurrent.futures.ProcessPoolExecutor``: one dead worker breaks the whole executor
and fails every job in it, and a running call can't be cancelled. Here each worker is watched on
its own (its pipe and its process sentinel are registered with the event loop), so a worker that
dies takes only its own job with it and is replaced, and a running job is cancelled by a message
it reads between optimizer iterations. The pool knows nothing of job states: it reports events to
its :class:`PoolEvents` (the job backend), which decides.
"""

from __future__ import annotations

import asyncio
import logging
import multiprocessing as mp
import time
from dataclasses import dataclass, field
from typing import Protocol

from ...errors import NotReady
from ...settings import Settings
from ..base import timeout_error
from .worker import worker_main

log = logging.getLogger("graingrasp.pool")

#: How long a cancelled or timed-out job may take to notice before its worker is killed.
CANCEL_GRACE_S = 10.0
#: How long stop() waits for workers to leave at their next iteration before killing them.
STOP_GRACE_S = 3.0
#: Longest wait for a worker to load its models.
STARTUP_TIMEOUT_S = 300.0
RESPAWN_BACKOFF_S = 2.0


class PoolEvents(Protocol):
    def on_progress(self, job_id: str, done: int, total: int) -> None: ...
    def on_result(self, job_id: str, result: dict) -> None: ...
    def on_failed(self, job_id: str, error: dict) -> None: ...
    def on_cancelled(self, job_id: str, reason: str) -> None: ...
    def on_lost(self, job_id: str, detail: str) -> None: ...
    def on_idle(self) -> None: ...


@dataclass
class Worker:
    slot: int
    process: mp.Process
    conn: object
    pid: int | None = None
    ready: bool = False
    job_id: str | None = None
    #: Why the parent asked the running job to stop: "cancelled" or "timeout".
    stop_reason: str | None = None
    timers: list = field(default_factory=list)
    started_at: float = 0.0

    def clear_job(self) -> None:
        self.job_id, self.stop_reason = None, None
        for t in self.timers:
            t.cancel()
        self.timers.clear()


class WorkerPool:
    def __init__(self, settings: Settings, events: PoolEvents):
        self.settings = settings
        self.events = events
        self._ctx = mp.get_context("spawn")
        self._workers: dict[int, Worker] = {}
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stopping = False
        self.restarts = 0
        self._first_ready: dict[int, asyncio.Future] = {}

    # --- life cycle ---
    async def start(self) -> None:
        """Spawn the workers and wait until each has loaded its models; NotReady if one can't."""
        self._loop = asyncio.get_running_loop()
        for slot in range(self.settings.workers):
            self._first_ready[slot] = self._loop.create_future()
            self._spawn(slot)
        try:
            await asyncio.wait_for(asyncio.gather(*self._first_ready.values()), STARTUP_TIMEOUT_S)
        except TimeoutError:
            await self.stop()
            raise NotReady(f"workers did not load their models within {STARTUP_TIMEOUT_S:g} s") from None
        except NotReady:
            await self.stop()
            raise

    async def stop(self) -> None:
        """Stop every worker; jobs they were running stay 'running' in the store and run again on
        the next start."""
        self._stopping = True
        for w in list(self._workers.values()):
            self._unwatch(w)
            try:
                w.conn.send(("stop",))
            except OSError:
                pass
        deadline = time.monotonic() + STOP_GRACE_S
        for w in list(self._workers.values()):
            while w.process.is_alive() and time.monotonic() < deadline:
                await asyncio.sleep(0.05)
            if w.process.is_alive():
                log.warning("worker %s did not stop within %g s: killing it", w.pid, STOP_GRACE_S)
                w.process.kill()
            w.process.join(1.0)
            w.conn.close()
            w.clear_job()
        self._workers.clear()

    def _spawn(self, slot: int) -> None:
        parent, child = self._ctx.Pipe(duplex=True)
        proc = self._ctx.Process(
            target=worker_main, args=(child, self.settings.model_dump()), name=f"graingrasp-worker-{slot}", daemon=True
        )
        proc.start()
        child.close()
        w = Worker(slot, proc, parent)
        self._workers[slot] = w
        self._loop.add_reader(parent.fileno(), self._readable, w)
        self._loop.add_reader(proc.sentinel, self._exited, w)

    def _unwatch(self, w: Worker) -> None:
        for fd in (w.conn.fileno(), w.process.sentinel):
            try:
                self._loop.remove_reader(fd)
            except (ValueError, OSError):
                pass

    # --- state ---
    @property
    def alive(self) -> int:
        return sum(1 for w in self._workers.values() if w.ready and w.process.is_alive())

    @property
    def idle(self) -> int:
        return sum(1 for w in self._workers.values() if w.ready and w.job_id is None)

    @property
    def running(self) -> dict[str, Worker]:
        return {w.job_id: w for w in self._workers.values() if w.job_id is not None}

    def worker_pids(self) -> dict[str, int]:
        """job id -> pid of the worker running it (what the fault-injection tests kill)."""
        return {w.job_id: w.pid for w in self._workers.values() if w.job_id is not None and w.pid}

    # --- jobs ---
    def dispatch(self, job_id: str, stored: tuple) -> bool:
        """Start a job on an idle worker; False when none is idle."""
        w = next((w for w in self._workers.values() if w.ready and w.job_id is None), None)
        if w is None:
            return False
        w.job_id, w.started_at = job_id, time.monotonic()
        try:
            w.conn.send(("run", job_id, stored))
        except OSError:
            # It died between its last message and now; its sentinel reports the loss.
            return True
        w.timers.append(self._loop.call_later(self.settings.job_timeout_s, self._stop_job, w, job_id, "timeout"))
        return True

    def cancel(self, job_id: str) -> bool:
        """Ask the worker running ``job_id`` to stop; False if no worker runs it."""
        w = self.running.get(job_id)
        if w is None:
            return False
        self._stop_job(w, job_id, "cancelled")
        return True

    def _stop_job(self, w: Worker, job_id: str, reason: str) -> None:
        if w.job_id != job_id or w.stop_reason is not None:
            return
        w.stop_reason = reason
        try:
            w.conn.send(("cancel", job_id, reason))
        except OSError:
            return
        w.timers.append(self._loop.call_later(CANCEL_GRACE_S, self._kill_if_still, w, job_id))

    def _kill_if_still(self, w: Worker, job_id: str) -> None:
        if w.job_id == job_id and w.process.is_alive():
            log.warning("worker %s did not stop job %s within %g s: killing it", w.pid, job_id, CANCEL_GRACE_S)
            w.process.kill()

    # --- events from workers ---
    def _readable(self, w: Worker) -> None:
        try:
            while w.conn.poll():
                self._handle(w, w.conn.recv())
        except (EOFError, OSError):
            try:
                self._loop.remove_reader(w.conn.fileno())
            except (ValueError, OSError):
                pass

    def _handle(self, w: Worker, msg: tuple) -> None:
        kind = msg[0]
        if self._stopping:
            return
        if kind == "ready":
            w.ready, w.pid = True, msg[1]
            fut = self._first_ready.get(w.slot)
            if fut is not None and not fut.done():
                fut.set_result(w.pid)
            log.info("worker %s ready", w.pid, extra={"worker_pid": w.pid})
            self.events.on_idle()
            return
        if kind == "fatal":
            fut = self._first_ready.get(w.slot)
            if fut is not None and not fut.done():
                fut.set_exception(NotReady(f"a worker could not load the models: {msg[1]}"))
            else:
                log.error("a replacement worker could not load the models: %s", msg[1])
            return
        job_id = msg[1]
        if job_id != w.job_id:
            return  # a message about a job this worker was already relieved of
        if kind == "progress":
            self.events.on_progress(job_id, msg[2], msg[3])
            return
        reason = w.stop_reason
        w.clear_job()
        if kind == "done":
            self.events.on_result(job_id, msg[2])
        elif kind == "failed":
            self.events.on_failed(job_id, msg[2])
        elif kind == "cancelled":
            if reason == "timeout":
                self.events.on_failed(job_id, timeout_error(self.settings.job_timeout_s))
            else:
                self.events.on_cancelled(job_id, msg[2])
        self.events.on_idle()

    def _exited(self, w: Worker) -> None:
        # Messages sent just before the exit (a result, say) are still in the pipe: read them first.
        self._readable(w)
        self._unwatch(w)
        w.process.join(0.5)
        code = w.process.exitcode
        w.conn.close()
        if self._workers.get(w.slot) is w:
            del self._workers[w.slot]
        if self._stopping:
            return
        how = f"signal {-code}" if code is not None and code < 0 else f"exit code {code}"
        job_id, reason = w.job_id, w.stop_reason
        w.clear_job()
        log.warning(
            "worker %s died (%s)%s",
            w.pid,
            how,
            f" running job {job_id}" if job_id else "",
            extra={"job_id": job_id, "worker_pid": w.pid},
        )
        fut = self._first_ready.get(w.slot)
        if fut is not None and not fut.done():
            fut.set_exception(NotReady(f"a worker died while loading the models ({how})"))
            return
        self.restarts += 1
        if job_id is not None:
            if reason == "timeout":
                self.events.on_failed(job_id, timeout_error(self.settings.job_timeout_s))
            elif reason == "cancelled":
                self.events.on_cancelled(job_id, "cancelled (its worker was stopped)")
            else:
                self.events.on_lost(job_id, f"the worker process (pid {w.pid}) died with {how} while running it")
        self._loop.call_later(0 if w.ready else RESPAWN_BACKOFF_S, self._respawn, w.slot)

    def _respawn(self, slot: int) -> None:
        if not self._stopping and slot not in self._workers:
            self._spawn(slot)
