"""Liveness, readiness and what the service is running."""

from __future__ import annotations

from fastapi import APIRouter, Request
from pydantic import BaseModel

import model

router = APIRouter()


class HandModelPublic(BaseModel):
    name: str
    hash: str
    vertices: int


class InfoPublic(BaseModel):
    version: str
    hand_model: HandModelPublic


@router.get("/healthz")
def healthz() -> dict[str, str]:
    return {"status": "ok"}


@router.get("/readyz")
def readyz(request: Request) -> dict[str, str]:
    return {"status": "ready" if getattr(request.app.state, "hand", None) is not None else "loading"}


@router.get("/info", response_model=InfoPublic)
def info(request: Request) -> InfoPublic:
    hand = request.app.state.hand
    return InfoPublic(
        version=model.__version__,
        hand_model=HandModelPublic(name=hand.name, hash=hand.hash, vertices=hand.num_vertices),
    )
