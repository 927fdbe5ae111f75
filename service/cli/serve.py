"""``graingrasp serve``: start the HTTP service."""

from __future__ import annotations

import argparse

from ..settings import Settings


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("serve", help="start the HTTP service")
    p.add_argument("--host", default=None, help="bind address (default $GRAINGRASP_HOST or 127.0.0.1)")
    p.add_argument("--port", type=int, default=None, help="HTTP port (default $GRAINGRASP_PORT or 8000)")
    p.add_argument("--model", default=None, help="hand model: 'builtin' or a MANO_RIGHT.pkl path")
    p.add_argument("--cvae", default=None, help="CVAE weights: 'shipped' (default), a path, or 'none'")
    p.add_argument("--classifier", default=None, help="classifier weights: 'shipped' (default), a path, or 'none'")
    p.set_defaults(func=cmd_serve)


def cmd_serve(args: argparse.Namespace) -> int:
    import uvicorn

    from ..app import create_app

    given = (
        ("host", args.host), ("port", args.port), ("mano_model", args.model), ("cvae_weights", args.cvae),
        ("classifier_weights", args.classifier),
    )  # fmt: skip
    overrides = {k: v for k, v in given if v is not None}
    settings = Settings(**overrides)
    uvicorn.run(create_app(settings), host=settings.host, port=settings.port, log_level="info")
    return 0
