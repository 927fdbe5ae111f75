"""POST /grasp and the job resource: GET/DELETE /jobs/{id}, the hand mesh as OBJ, PLY or GLB."""

from __future__ import annotations

import asyncio
from typing import Literal

from fastapi import APIRouter, Depends, Query, Request, Response
from fastapi.responses import JSONResponse

from model.errors import InputError

from ..errors import JobNotDone
from ..jobs.spec import check_grasp
from .bodies import Body, read_body, upload_schema
from .schemas import GraspOptions, GraspRequest, JobOut, job_out
from .security import require_key

router = APIRouter(tags=["grasps"])

MESH_MEDIA = {"obj": "model/obj", "ply": "application/ply", "glb": "model/gltf-binary"}


def _wait_limit(request: Request, wait: float) -> float:
    limit = request.app.state.settings.max_wait_s
    if wait > limit:
        raise InputError(f"wait may be at most {limit:g} s on this service, got {wait:g}", "wait")
    return wait


def _job_response(request: Request, view, status: int) -> JSONResponse:
    body = job_out(view, request.app.state.runtime.faces(view.result))
    return JSONResponse(body, status_code=status, headers={"Location": f"/jobs/{view.id}"})


def _checked(got: Body, settings):
    """The job, checked whole (decoding, the cloud's checks): blocking, run in a thread."""
    body = got.options
    points = body.cloud() if got.points is None else got.points
    return check_grasp(body.spec(points, got.labels, got.depth, got.mesh), settings)


@router.post(
    "/grasp",
    status_code=202,
    response_model=JobOut,
    summary="Queue a DCoG grasp job",
    description="Answers 202 with the job and a Location header; with `?wait=S` it waits up to S seconds and "
    "answers 200 with the finished job if it ends by then. 429 with Retry-After when the queue is full.",
    responses={200: {"model": JobOut, "description": "the job ended within `wait`"}},
    openapi_extra={
        "requestBody": {
            "required": True,
            "content": {
                "application/json": {"schema": {"$ref": "#/components/schemas/GraspRequest"}},
                "multipart/form-data": {"schema": upload_schema(GraspOptions)},
            },
        }
    },
)
async def grasp(
    request: Request,
    wait: float = Query(0.0, ge=0, description="seconds to wait for the result"),
    owner: str | None = Depends(require_key),
):
    rt = request.app.state.runtime
    wait = _wait_limit(request, wait)
    got = await read_body(request, GraspRequest, GraspOptions, rt.settings)
    spec = await asyncio.to_thread(_checked, got, rt.settings)
    view = await rt.backend.submit(spec, owner)
    if wait > 0:
        view = await rt.backend.wait(view.id, wait)
    return _job_response(request, view, 200 if view.done else 202)


@router.get("/jobs/{job_id}", response_model=JobOut, summary="A job's state, progress and result")
async def get_job(
    request: Request,
    job_id: str,
    wait: float = Query(0.0, ge=0, description="seconds to wait for the job to end"),
    owner: str | None = Depends(require_key),
):
    rt = request.app.state.runtime
    wait = _wait_limit(request, wait)
    view = await rt.backend.wait(job_id, wait, owner) if wait > 0 else await rt.backend.get(job_id, owner)
    return _job_response(request, view, 200)


@router.delete("/jobs/{job_id}", response_model=JobOut, summary="Cancel a queued or running job")
async def cancel_job(request: Request, job_id: str, owner: str | None = Depends(require_key)):
    """A queued job is cancelled at once; a running one stops at its next iteration (its state turns
    'cancelled' then; `cancel_requested` is true meanwhile). A finished job is left as it is."""
    view = await request.app.state.runtime.backend.cancel(job_id, owner)
    return _job_response(request, view, 200)


@router.get(
    "/jobs/{job_id}/hand.{fmt}",
    summary="The chosen hand (or the k-th of n_grasps) as a mesh, in the request's frame and units",
    responses={200: {"content": {m: {} for m in MESH_MEDIA.values()}}},
)
async def hand_mesh(
    request: Request,
    job_id: str,
    fmt: Literal["obj", "ply", "glb"],
    grasp: int | None = Query(default=None, ge=0, description="which of the result's grasps (0: the answer)"),
    owner: str | None = Depends(require_key),
):
    import trimesh

    rt = request.app.state.runtime
    view = await rt.backend.get(job_id, owner)
    if view.state != "succeeded":
        raise JobNotDone(job_id, view.state)
    vertices = view.result["vertices"]
    if grasp is not None:
        grasps = view.result.get("grasps") or []
        if grasp >= len(grasps):
            raise InputError(f"grasp must be in 0..{len(grasps) - 1}: this job has {len(grasps)} grasp(s)", "grasp")
        vertices = grasps[grasp]["vertices"]
    mesh = trimesh.Trimesh(vertices, rt.faces(view.result), process=False)
    data = mesh.export(file_type=fmt)
    if isinstance(data, str):
        data = data.encode()
    name = f"hand-{job_id}" if grasp is None else f"hand-{job_id}-{grasp}"
    return Response(
        data, media_type=MESH_MEDIA[fmt], headers={"Content-Disposition": f'attachment; filename="{name}.{fmt}"'}
    )
