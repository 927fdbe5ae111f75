"""POST /contact_maps: per-fingertip contact maps for a cloud, synchronously."""

from __future__ import annotations

from fastapi import APIRouter, Depends, Request

from .bodies import read_body, upload_schema
from .schemas import FINGER_NAMES, ContactMapsOptions, ContactMapsRequest, ContactMapsResponse
from .security import require_key

router = APIRouter(tags=["contact maps"])


@router.post(
    "/contact_maps",
    response_model=ContactMapsResponse,
    summary="Contact maps from the CVAE, one per sample of z",
    openapi_extra={
        "requestBody": {
            "required": True,
            "content": {
                "application/json": {"schema": {"$ref": "#/components/schemas/ContactMapsRequest"}},
                "multipart/form-data": {"schema": upload_schema(ContactMapsOptions)},
            },
        }
    },
)
async def contact_maps(request: Request, owner: str | None = Depends(require_key)) -> ContactMapsResponse:
    rt = request.app.state.runtime
    got = await read_body(request, ContactMapsRequest, ContactMapsOptions, rt.settings)
    body = got.options
    pts = body.cloud() if got.points is None else got.points
    camera = body.camera if got.depth is None else got.depth.sensor(body.camera)[0]
    contact, avoid = body.regions()
    maps = await rt.contact_maps(
        pts, body.units, body.n_samples, body.seed, camera, body.remove_outliers, contact, avoid, body.hand
    )
    notes = ([] if got.depth is None else got.depth.notes) + maps.notes
    return ContactMapsResponse(
        labels=maps.labels.astype(int).tolist(),
        fingers=list(FINGER_NAMES),
        source=maps.source,
        seed=maps.seed,
        notes=notes,
        hand_model=rt.pipeline.hand(body.hand).identity(),
    )
