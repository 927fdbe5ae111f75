"""``graingrasp health``: the container health check (exit 0 healthy, 1 not), without torch.

The API: its /readyz answers 200. A worker: a heartbeat of one of this host's worker processes is
in Redis (each process beats every 5 s once its models are loaded).
"""

from __future__ import annotations

import argparse
import socket
import sys
import urllib.error
import urllib.request

from ..settings import Settings


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("health", help="exit 0 if the local API (or, with --worker, this host's worker) is healthy")
    p.add_argument("--worker", action="store_true", help="check this host's Celery worker processes instead")
    p.add_argument("--url", default=None, help="readiness URL (default http://127.0.0.1:$GRAINGRASP_PORT/readyz)")
    p.add_argument("--timeout", type=float, default=3.0)
    p.set_defaults(func=cmd_health)


def cmd_health(args: argparse.Namespace) -> int:
    settings = Settings()
    if args.worker:
        return _worker(settings, args.timeout)
    url = args.url or f"http://127.0.0.1:{settings.port}/readyz"
    try:
        with urllib.request.urlopen(url, timeout=args.timeout) as r:
            ok = r.status == 200
    except (urllib.error.URLError, OSError) as exc:
        print(f"unhealthy: {url}: {exc}", file=sys.stderr)
        return 1
    return 0 if ok else 1


def _worker(settings: Settings, timeout: float) -> int:
    import redis

    from ..jobs.celery.records import Keys

    if not settings.broker_url:
        print("unhealthy: no broker configured ($GRAINGRASP_BROKER_URL)", file=sys.stderr)
        return 1
    pattern = Keys(settings.redis_prefix).worker(f"{socket.gethostname()}:*")
    try:
        client = redis.Redis.from_url(settings.broker_url, socket_timeout=timeout, socket_connect_timeout=timeout)
        alive = sum(1 for _ in client.scan_iter(match=pattern, count=100))
    except redis.RedisError as exc:
        print(f"unhealthy: broker: {exc}", file=sys.stderr)
        return 1
    if not alive:
        print(f"unhealthy: no worker process of {socket.gethostname()} has a heartbeat", file=sys.stderr)
        return 1
    return 0
