"""Builds the FastAPI application over a :class:`~service.runtime.Runtime`; routes live in
``service/api``."""

from __future__ import annotations

import time
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi

import model

from .api import contact_maps, grasp, health, problems, viewer
from .api.limits import BodyLimit
from .api.schemas import ContactMapsRequest, GraspRequest
from .runtime import Runtime
from .settings import Settings


def create_app(settings: Settings | None = None, runtime: Runtime | None = None) -> FastAPI:
    """With ``runtime`` the caller has started it (``graingrasp serve`` shares it with gRPC);
    without, the app loads and starts its own in its lifespan."""
    settings = runtime.settings if runtime is not None else (settings or Settings())

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        if runtime is not None:
            app.state.runtime = runtime
            yield
            return
        # Load once at start-up so a bad hand model or weights file fails the start, not a request.
        own = Runtime.load(settings)
        await own.start()
        app.state.runtime = own
        try:
            yield
        finally:
            await own.stop()

    app = FastAPI(
        title="GrainGrasp",
        version=model.__version__,
        summary="Per-fingertip contact maps and DCoG dexterous grasps for object point clouds",
        lifespan=lifespan,
    )
    app.state.settings = settings
    problems.install(app)
    for r in (health.router, contact_maps.router, grasp.router, viewer.router):
        app.include_router(r)
    app.add_middleware(RequestMetrics)
    app.add_middleware(BodyLimit, limit=settings.max_body_bytes, timeout_s=settings.body_timeout_s)
    if settings.cors_origins:
        # Closed unless origins are named: a browser page elsewhere can't drive this service.
        from fastapi.middleware.cors import CORSMiddleware

        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_methods=["GET", "POST", "DELETE"],
            allow_headers=["Content-Type", "X-API-Key"],
            expose_headers=["Location", "Retry-After"],
        )
    _document_bodies(app)
    return app


class RequestMetrics:
    """Counts and times every request by route template (not raw path, so ids don't explode)."""

    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        status = [500]

        async def sending(msg):
            if msg["type"] == "http.response.start":
                status[0] = msg["status"]
            await send(msg)

        t0 = time.perf_counter()
        try:
            await self.app(scope, receive, sending)
        finally:
            rt = getattr(scope["app"].state, "runtime", None) if "app" in scope else None
            if rt is not None:
                route = getattr(scope.get("route"), "path", "unmatched")
                rt.metrics.requests.labels(route, scope["method"], str(status[0])).inc()
                rt.metrics.latency.labels(route, scope["method"]).observe(time.perf_counter() - t0)


def _document_bodies(app: FastAPI) -> None:
    """The bodies that routes read themselves (JSON or multipart) still appear in the schema."""

    def openapi():
        if app.openapi_schema is None:
            schema = get_openapi(title=app.title, version=app.version, summary=app.summary, routes=app.routes)
            comps = schema.setdefault("components", {}).setdefault("schemas", {})
            for m in (ContactMapsRequest, GraspRequest):
                s = m.model_json_schema(ref_template="#/components/schemas/{model}", by_alias=True)
                comps.update(s.pop("$defs", {}))
                comps[m.__name__] = s
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi
