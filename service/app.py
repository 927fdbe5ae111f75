"""Builds the FastAPI application; routes live in ``service/api``."""

from __future__ import annotations

from contextlib import asynccontextmanager

from fastapi import FastAPI

import model

from .api import health
from .settings import Settings


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        from .hand_models import cached_hand_asset
        from .learned import load_pipeline

        # Load once at start-up so a bad hand model or weights file fails the start, not a request.
        app.state.hand = cached_hand_asset(settings.mano_model)
        app.state.pipeline, app.state.weights = load_pipeline(settings, app.state.hand)
        yield

    app = FastAPI(title="GrainGrasp", version=model.__version__, lifespan=lifespan)
    app.state.settings = settings
    app.include_router(health.router)
    return app
