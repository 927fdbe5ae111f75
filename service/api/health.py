"""Liveness, readiness, metrics and what the service is running."""

from __future__ import annotations

from fastapi import APIRouter, Request, Response
from fastapi.responses import JSONResponse
from prometheus_client import CONTENT_TYPE_LATEST
from pydantic import BaseModel

import model

from ..errors import NotReady

router = APIRouter(tags=["service"])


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
    workers: int
    threads_per_worker: int
    limits: dict[str, int | float]
    api_keys: bool


LIMIT_FIELDS = (
    "max_body_bytes",
    "min_points",
    "max_points",
    "mesh_samples",
    "max_mesh_faces",
    "max_iterations",
    "max_directions",
    "max_samples",
    "queue_depth",
    "job_timeout_s",
    "result_ttl_s",
    "max_wait_s",
    "max_attempts",
)


@router.get("/healthz", summary="Liveness: the process answers")
def healthz() -> dict[str, str]:
    return {"status": "ok"}


@router.get("/readyz", summary="Readiness: models loaded, workers up (and the broker reachable)")
async def readyz(request: Request):
    rt = getattr(request.app.state, "runtime", None)
    ready = rt is not None and await rt.backend.is_ready()
    try:
        alive = 0 if rt is None else (await rt.backend.stats()).workers_alive
    except NotReady:  # the broker is away
        alive = 0
    if not ready:
        return JSONResponse(
            {"status": "not ready", "workers_alive": alive}, status_code=503, headers={"Retry-After": "5"}
        )
    return {"status": "ready", "workers_alive": alive}


@router.get("/metrics", summary="Prometheus metrics", response_class=Response)
async def metrics(request: Request) -> Response:
    rt = request.app.state.runtime
    return Response(rt.metrics.render(await rt.backend.stats()), media_type=CONTENT_TYPE_LATEST)


@router.get("/info", response_model=InfoPublic, summary="Version, hand model, weights and limits")
def info(request: Request) -> InfoPublic:
    rt = request.app.state.runtime
    hand, pipe, s = rt.hand, rt.pipeline, rt.settings
    return InfoPublic(
        version=model.__version__,
        hand_model=HandModelPublic(name=hand.name, hash=hand.hash, vertices=hand.num_vertices),
        weights=[WeightsPublic(**vars(w)) for w in rt.weights],
        contact_maps="cvae" if pipe.cvae is not None else "geometric",
        e_net=pipe.classifier is not None,
        notes=list(pipe.notes),
        workers=s.workers,
        threads_per_worker=s.torch_threads,
        limits={k: getattr(s, k) for k in LIMIT_FIELDS},
        api_keys=bool(s.api_keys),
    )
