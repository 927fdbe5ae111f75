"""``graingrasp worker``: a Celery worker that runs grasp jobs from the Redis broker."""

from __future__ import annotations

import argparse
import os

from model.errors import InputError

from ..settings import Settings


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("worker", help="run a Celery worker for grasp jobs (needs $GRAINGRASP_BROKER_URL)")
    p.add_argument("--broker", default=None, help="broker URL, redis://HOST:6379/0 (default $GRAINGRASP_BROKER_URL)")
    p.add_argument("--concurrency", type=int, default=None, help="worker processes (default: one per core)")
    p.add_argument("--threads", type=int, default=None, help="torch threads per process (default cores // processes)")
    p.add_argument("--max-jobs", type=int, default=None, help="jobs after which a process is replaced (default 200)")
    p.add_argument("--hostname", default="graingrasp@%h", help="Celery node name")
    p.add_argument("--loglevel", default="INFO")
    p.set_defaults(func=cmd_worker)


def cmd_worker(args: argparse.Namespace) -> int:
    from ..jobs.celery.app import QUEUE, celery_app
    from ..logs import configure_logging

    given = (
        ("broker_url", args.broker),
        ("workers", args.concurrency),
        ("threads_per_worker", args.threads),
        ("worker_max_jobs", args.max_jobs),
    )
    settings = Settings(**{k: v for k, v in given if v is not None})
    if not settings.broker_url:
        raise InputError(
            "graingrasp worker needs a broker: --broker redis://HOST:6379/0 or $GRAINGRASP_BROKER_URL", "broker"
        )
    configure_logging(settings.json_logs)
    # SIGTERM (docker stop, systemd) as Celery's cold shutdown with its soft timeout: jobs still
    # running after it go back to the queue, instead of a warm shutdown waiting up to a job timeout.
    os.environ.setdefault("REMAP_SIGTERM", "SIGQUIT")
    app = celery_app(settings)
    app.worker_main(
        [
            "worker",
            f"--concurrency={settings.workers}",
            "--pool=prefork",
            f"--loglevel={args.loglevel}",
            f"--queues={QUEUE}",
            f"--hostname={args.hostname}",
            "--prefetch-multiplier=1",
            f"--max-tasks-per-child={settings.worker_max_jobs}",
            "--without-gossip",
            "--without-mingle",
        ]
    )
    return 0
