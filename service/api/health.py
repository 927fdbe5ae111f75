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


class WeightsPublic(BaseModel):
    part: str
    source: str
    file: str
    sha256: str
    parameters: int


class InfoPublic(BaseModel):
    version: str
    hand_model: HandModelPublic
    weights: list[WeightsPublic]
    contact_maps: str
    e_net: bool
    notes: list[str]


@router.get("/healthz")
def healthz() -> dict[str, str]:
    return {"status": "ok"}


@router.get("/readyz")
def readyz(request: Request) -> dict[str, str]:
    return {"status": "ready" if getattr(request.app.state, "pipeline", None) is not None else "loading"}


@router.get("/info", response_model=InfoPublic)
def info(request: Request) -> InfoPublic:
    hand, pipe = request.app.state.hand, request.app.state.pipeline
    return InfoPublic(
        version=model.__version__,
        hand_model=HandModelPublic(name=hand.name, hash=hand.hash, vertices=hand.num_vertices),
        weights=[WeightsPublic(**vars(w)) for w in request.app.state.weights],
        contact_maps="cvae" if pipe.cvae is not None else "geometric",
        e_net=pipe.classifier is not None,
        notes=list(pipe.notes),
    )
