"""The browser viewer: ``GET /viewer`` (one page, our own small JS, plotly.js from the installed
plotly wheel), its example objects, and ``POST /viewer/cloud``, which turns an upload into the cloud
the service would use so the page can draw it and send the same points to both endpoints."""

from __future__ import annotations

import asyncio
import io
import json
from functools import lru_cache
from importlib import resources
from pathlib import Path, PurePath
from typing import get_args

import numpy as np
from fastapi import APIRouter, Depends, HTTPException, Query, Request, Response
from fastapi.responses import FileResponse, RedirectResponse
from starlette.datastructures import UploadFile

from model.errors import InputError

from .bodies import UPLOAD_SUFFIXES, _cloud_from_upload
from .schemas import Units
from .security import require_key

router = APIRouter(tags=["viewer"])

STATIC = Path(__file__).with_name("static")
EXAMPLE_POINTS = 3000
EXAMPLE_SEED = 0
#: A year: the file only changes when the plotly wheel does, and its URL is the page's.
PLOTLY_CACHE = "public, max-age=31536000"

#: name -> (catalogue object id, description), all from the held-out test split. The block shape is
#: there for a non-convex object (not the mug: the shipped CVAE gives it no thumb).
EXAMPLES: dict[str, tuple[str, str]] = {
    "box": ("prim/box_090x054x036mm", "a 9 x 5.4 x 3.6 cm box (held-out test split)"),
    "cylinder": ("prim/cylinder_d053_h150mm", "a cylinder 5.3 cm across, 15 cm tall (held-out test split)"),
    "oval-puck": ("pb/toy_cylinder", "pybullet_data's oval puck, 5.8 x 7.7 x 11.5 cm (held-out test split)"),
    "block-shape": (
        "pb/random_044",
        "pybullet_data's random_urdfs/044, a non-convex 9.3 cm block shape (held-out test split)",
    ),
}


def plotly_js_path() -> Path:
    """plotly.min.js inside the installed plotly wheel: the page never reaches a CDN."""
    path = Path(str(resources.files("plotly") / "package_data" / "plotly.min.js"))
    if not path.is_file():
        raise RuntimeError(f"the plotly wheel has no {path}; reinstall plotly")
    return path


@lru_cache(maxsize=len(EXAMPLES))
def example_points(name: str) -> np.ndarray:
    """(3000, 3) float64 metres on the example's surface, in the catalogue's upright pose, the same
    on every call and every machine (a fixed seed, rounded to micrometres so the JSON stays small)."""
    from model.objects import load_object, sample_surface

    mesh = load_object(EXAMPLES[name][0])
    pts = sample_surface(mesh, EXAMPLE_POINTS, EXAMPLE_SEED).points.astype(np.float64)
    return np.round(pts, 6)


@lru_cache(maxsize=len(EXAMPLES))
def example_view(name: str) -> tuple[np.ndarray, np.ndarray]:
    """(points (3000, 3), camera (3,)) metres: the example as a camera in front of it, above and to
    one side, sees it (:func:`model.objects.views.camera_view`), the same on every call."""
    from model.objects import load_object
    from model.objects.views import camera_view

    mesh = load_object(EXAMPLES[name][0])
    centre, radius = mesh.bounds.mean(0), float(np.linalg.norm(mesh.extents)) / 2
    direction = np.array([0.35, -1.0, 0.6]) / np.linalg.norm([0.35, -1.0, 0.6])
    v = camera_view(mesh, EXAMPLE_POINTS, EXAMPLE_SEED, camera=centre + 4.0 * radius * direction)
    return np.round(v.points, 6), np.round(v.camera, 6)


@router.get("/", include_in_schema=False)
async def root() -> RedirectResponse:
    return RedirectResponse("/viewer", status_code=307)


@router.get("/viewer", include_in_schema=False)
async def page() -> FileResponse:
    # no-cache, not no-store: the browser revalidates, so a new release's page is seen at once.
    return FileResponse(STATIC / "viewer.html", media_type="text/html", headers={"Cache-Control": "no-cache"})


@router.get("/viewer/viewer.js", include_in_schema=False)
async def page_script() -> FileResponse:
    return FileResponse(STATIC / "viewer.js", media_type="text/javascript", headers={"Cache-Control": "no-cache"})


@router.get("/viewer/plotly.min.js", include_in_schema=False)
async def plotly_js() -> FileResponse:
    return FileResponse(plotly_js_path(), media_type="text/javascript", headers={"Cache-Control": PLOTLY_CACHE})


@router.get("/viewer/examples", summary="The viewer's example objects")
async def examples() -> list[dict[str, str]]:
    return [{"name": n, "object_id": oid, "description": d} for n, (oid, d) in EXAMPLES.items()]


@router.get(
    "/viewer/examples/{name}",
    summary="An example object's cloud: 3000 points in metres",
    responses={200: {"content": {"application/json": {}, "application/octet-stream": {}}}},
)
async def example(
    name: str,
    format: str = Query("json", pattern="^(json|npy)$"),
    view: str = Query("whole", pattern="^(whole|partial)$", description="partial: what one camera sees"),
) -> Response:
    if name not in EXAMPLES:
        raise HTTPException(404, f"no example {name!r}; the examples are {', '.join(EXAMPLES)}")
    if view == "partial":
        pts, camera = await asyncio.to_thread(example_view, name)
        oid, description = EXAMPLES[name]
        body = {
            "name": name,
            "object_id": oid,
            "description": f"{description}, as one camera sees it",
            "units": "m",
            "points": pts.tolist(),
            "camera": camera.tolist(),
        }
        return Response(json.dumps(body), media_type="application/json")
    pts = await asyncio.to_thread(example_points, name)
    if format == "npy":
        buf = io.BytesIO()
        np.save(buf, pts)
        return Response(
            buf.getvalue(),
            media_type="application/octet-stream",
            headers={"Content-Disposition": f'attachment; filename="{name}.npy"'},
        )
    oid, description = EXAMPLES[name]
    body = {"name": name, "object_id": oid, "description": description, "units": "m", "points": pts.tolist()}
    return Response(json.dumps(body), media_type="application/json")


@router.post(
    "/viewer/cloud",
    summary="The cloud the service makes of an upload",
    description="Multipart: `file` (.npy or a mesh), optional `units` (echoed) and `seed` (the mesh sampling's, "
    "as /contact_maps and /grasp use it). Answers `{points, units, seed}`; the points are in the file's units. "
    "Or `depth` (a 16-bit .png in mm or a float32 .npy in m) with `intrinsics` ({fx, fy, cx, cy}) and optionally "
    "`mask` and `depth_units`: answers the object's points in the camera's frame (metres), the camera (the "
    "origin), the fitted table as `support_plane` and notes.",
)
async def cloud(request: Request, owner: str | None = Depends(require_key)) -> Response:
    settings = request.app.state.settings
    form = await request.form(max_files=2, max_fields=6, max_part_size=settings.max_body_bytes)
    if isinstance(form.get("depth"), UploadFile):
        return await _depth_cloud(form)
    upload = form.get("file")
    if not isinstance(upload, UploadFile):
        raise InputError("send the cloud or mesh as the multipart field 'file'", "file")
    units = form.get("units") or "m"
    if units not in get_args(Units):
        raise InputError(f"units must be one of {', '.join(get_args(Units))}, got {units!r}", "units")
    try:
        seed = int(form.get("seed") or 0)
    except ValueError:
        raise InputError(f"seed must be an integer, got {form.get('seed')!r}", "seed") from None
    if not 0 <= seed <= 2**31 - 1:
        raise InputError(f"seed must be in 0..{2**31 - 1}, got {seed}", "seed")
    suffix = PurePath(upload.filename or "").suffix.lower()
    if suffix not in UPLOAD_SUFFIXES:
        raise InputError(
            f"file {upload.filename!r}: name it with one of {', '.join(UPLOAD_SUFFIXES)} so its type is known", "file"
        )
    data = await upload.read()
    pts, _ = await asyncio.to_thread(_cloud_from_upload, data, suffix, settings, seed)
    if not np.all(np.isfinite(pts)):
        raise InputError("the cloud has NaN or Inf coordinates", "file")
    body = {"points": pts.tolist(), "units": units, "seed": seed}
    return Response(json.dumps(body), media_type="application/json")


async def _depth_cloud(form) -> Response:
    from model.io.depth import read_object

    try:
        intr = json.loads(form.get("intrinsics") or "null")
    except json.JSONDecodeError:
        raise InputError("intrinsics must be a JSON object {fx, fy, cx, cy}", "intrinsics") from None
    if intr is None:
        raise InputError("a depth image needs the camera's intrinsics: {fx, fy, cx, cy} in pixels", "intrinsics")
    depth_part, mask_part = form.get("depth"), form.get("mask")
    data = await depth_part.read()
    has_mask = isinstance(mask_part, UploadFile)
    mask = await mask_part.read() if has_mask else None
    mask_name = (mask_part.filename or "") if has_mask else ""
    units = form.get("depth_units") or None
    name = depth_part.filename or ""
    found = await asyncio.to_thread(read_object, data, name, intr, mask, mask_name, units)
    camera, plane = found.sensor()
    body = {
        "points": np.round(found.points, 6).tolist(),
        "units": "m",
        "camera": camera,
        "support_plane": plane,
        "notes": found.notes,
    }
    return Response(json.dumps(body), media_type="application/json")
