"""The worker process of the local pool: loads the models once, then runs jobs sent over its pipe.

Messages from the parent: ("run", job_id, (options, points, contact_map)), ("cancel", job_id,
reason), ("stop",). To the parent: ("ready", pid), ("fatal", message), ("progress", job_id,
done, total), ("done", job_id, result), ("failed", job_id, error), ("cancelled", job_id, reason).
A running job reads cancellations between optimizer iterations, so cancelling costs at most one
iteration.
"""

from __future__ import annotations

import logging
import os
import signal
import time
import traceback

from model.errors import GrainGraspError

from ..base import error_body
from ..execute import StopJob, run_grasp_job
from ..spec import GraspSpec

PROGRESS_EVERY_S = 0.2
log = logging.getLogger("graingrasp.worker")


def worker_main(conn, settings_dict: dict) -> None:
    """Entry point of a spawned worker (never forked: torch thread pools do not survive fork)."""
    # Ctrl-C goes to the whole process group; the parent decides what happens to workers.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        import torch

        from ...learned import load_pipeline
        from ...settings import Settings

        settings = Settings(**settings_dict)
        # Before any torch op: workers x threads <= cores (oversubscribed threads wait on each other).
        torch.set_num_threads(settings.torch_threads)
        torch.set_num_interop_threads(1)
        pipeline = load_pipeline(settings)
    except Exception as exc:  # a bad weights file or hand model: the parent reports it and stops
        conn.send(("fatal", f"{type(exc).__name__}: {exc}"))
        return
    conn.send(("ready", os.getpid()))
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return  # the parent is gone
        if msg[0] == "stop":
            return
        if msg[0] != "run":
            continue  # a late cancel for a job that already ended
        _, job_id, stored = msg
        if _run(conn, pipeline, job_id, stored) == "shutdown":
            return


def _run(conn, pipeline, job_id: str, stored: tuple) -> str:
    """Run one job and report how it ended: 'done', 'failed', 'cancelled' or 'shutdown'."""
    last = [0.0]

    def progress(done: int, total: int) -> None:
        while conn.poll():
            m = conn.recv()
            if m[0] == "cancel" and m[1] == job_id:
                raise StopJob(m[2])
            if m[0] == "stop":
                raise StopJob("shutdown")
        t = time.monotonic()
        if t - last[0] >= PROGRESS_EVERY_S or done == total:
            last[0] = t
            conn.send(("progress", job_id, done, total))

    try:
        spec = GraspSpec.from_stored(*stored)
        result = run_grasp_job(pipeline, spec, progress)
    except StopJob as c:
        if c.reason == "shutdown":
            return "shutdown"  # the parent is stopping and reads nothing more
        conn.send(("cancelled", job_id, c.reason))
        return "cancelled"
    except Exception as exc:
        if not isinstance(exc, GrainGraspError):
            log.error("job %s raised\n%s", job_id, traceback.format_exc())
        conn.send(("failed", job_id, error_body(exc)))
        return "failed"
    conn.send(("done", job_id, result))
    return "done"
