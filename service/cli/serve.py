"""``graingrasp serve``: HTTP (uvicorn) and gRPC from one process over one job backend."""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import logging
import signal

from ..settings import Settings

log = logging.getLogger("graingrasp.serve")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("serve", help="start the HTTP and gRPC service")
    p.add_argument("--host", default=None, help="bind address (default $GRAINGRASP_HOST or 127.0.0.1)")
    p.add_argument("--port", type=int, default=None, help="HTTP port (default $GRAINGRASP_PORT or 8000)")
    p.add_argument("--grpc-port", type=int, default=None, help="gRPC port, 0 for none (default 50051)")
    p.add_argument("--workers", type=int, default=None, help="DCoG worker processes (default: one per core)")
    p.add_argument("--threads", type=int, default=None, help="torch threads per worker (default cores // workers)")
    p.add_argument("--queue-depth", type=int, default=None, help="queued jobs beyond which /grasp answers 429")
    p.add_argument("--job-store", default=None, help="SQLite file of accepted jobs (':memory:' keeps none)")
    p.add_argument("--broker", default=None, help="run jobs on Celery workers via this Redis URL instead of local ones")
    p.add_argument("--model", default=None, help="hand model: 'builtin' or a MANO_RIGHT.pkl path")
    p.add_argument("--left-model", default=None, help="left hand: a MANO_LEFT.pkl path (default: the right mirrored)")
    p.add_argument("--cvae", default=None, help="CVAE weights: 'shipped' (default), a path, or 'none'")
    p.add_argument("--classifier", default=None, help="classifier weights: 'shipped' (default), a path, or 'none'")
    p.set_defaults(func=cmd_serve)


def settings_from(args: argparse.Namespace) -> Settings:
    """Environment variables, then the flags given on top."""
    given = (
        ("host", args.host),
        ("port", args.port),
        ("grpc_port", args.grpc_port),
        ("workers", args.workers),
        ("threads_per_worker", args.threads),
        ("queue_depth", args.queue_depth),
        ("job_store", args.job_store),
        ("broker_url", args.broker),
        ("mano_model", args.model),
        ("mano_left_model", args.left_model),
        ("cvae_weights", args.cvae),
        ("classifier_weights", args.classifier),
    )
    return Settings(**{k: v for k, v in given if v is not None})


def cmd_serve(args: argparse.Namespace) -> int:
    from ..logs import configure_logging

    settings = settings_from(args)
    configure_logging(settings.json_logs)
    return asyncio.run(serve(settings))


def _server_class():
    import uvicorn

    class Server(uvicorn.Server):
        """uvicorn re-raises a captured SIGTERM once serve() returns, which would kill this process
        before gRPC and the workers are stopped; here the signal only asks uvicorn to exit."""

        @contextlib.contextmanager
        def capture_signals(self):
            original = {sig: signal.signal(sig, self.handle_exit) for sig in (signal.SIGINT, signal.SIGTERM)}
            try:
                yield
            finally:
                for sig, handler in original.items():
                    signal.signal(sig, handler)

    return Server


async def serve(settings: Settings) -> int:
    import torch
    import uvicorn

    from ..app import create_app

    _Server = _server_class()
    from ..runtime import Runtime

    # The API process only samples contact maps; the cores belong to the workers.
    torch.set_num_threads(1)
    runtime = Runtime.load(settings)
    await runtime.start()
    grpc_server = None
    try:
        if settings.grpc_port:
            from ..grpc.server import start_grpc

            grpc_server = await start_grpc(runtime, settings.host, settings.grpc_port)
            log.info("gRPC listening", extra={"address": f"{settings.host}:{settings.grpc_port}"})
        # Long-polling ?wait= requests must not hold a shutdown for minutes.
        config = uvicorn.Config(
            create_app(runtime=runtime),
            host=settings.host,
            port=settings.port,
            log_config=None,
            timeout_graceful_shutdown=5,
        )
        # On SIGINT/SIGTERM serve() returns, then gRPC and the workers stop, then we exit 0.
        await _Server(config).serve()
    finally:
        if grpc_server is not None:
            grpc_server.graingrasp_health_task.cancel()
            await grpc_server.stop(grace=2.0)
        await runtime.stop()
    return 0
