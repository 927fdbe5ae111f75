"""Reading request bodies: JSON (points or base64 float32) or multipart uploads (a .npy cloud or
a mesh, sampled to a cloud with trimesh, plus options as form fields).

Multipart fields: ``file`` (``.npy`` or ``.obj .ply .stl .glb``, told apart by the file name's
suffix) or ``depth`` (a 16-bit ``.png`` in millimetres or a float32 ``.npy`` in metres, with the
``intrinsics`` option and optionally a ``mask`` file: :mod:`model.io.depth`), optionally
``contact_map`` (a ``.npy`` file or a JSON list), and any option of the JSON body either one field
each (``units=mm``, ``n_samples=2``, ``finger_weights={"pinky": 0}``) or all together as
``options`` (a JSON object).
"""

from __future__ import annotations

import asyncio
import json
from pathlib import PurePath
from typing import NamedTuple

import numpy as np
from fastapi import Request
from pydantic import BaseModel
from starlette.datastructures import UploadFile

from model.errors import InputError
from model.io.cloud import MESH_SUFFIXES, load_labels, load_mesh, load_npy, sample_mesh
from model.io.depth import DepthObject, read_object

from ..errors import UnsupportedMediaType
from ..settings import Settings
from .schemas import labels_array

JSON_TYPES = ("application/json", "")
UPLOAD_SUFFIXES = (".npy", *MESH_SUFFIXES)


def _content_type(request: Request) -> str:
    return request.headers.get("content-type", "").split(";")[0].strip().lower()


def parse_json(raw: bytes) -> object:
    if not raw.strip():
        raise InputError("the request body is empty; send a JSON object", "body")
    try:
        return json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"the body is not valid JSON ({exc})", "body") from None


def _validated(raw: bytes, model: type[BaseModel]) -> BaseModel:
    data = parse_json(raw)
    if not isinstance(data, dict):
        raise InputError(f"the body must be a JSON object, got {type(data).__name__}", "body")
    return model.model_validate(data)


class Body(NamedTuple):
    """options: the validated model; points: (N, 3) for uploads (None: in the JSON body);
    labels: an uploaded contact map; depth: the object found in an uploaded depth image (its
    points are ``points``, camera frame, metres), or None."""

    options: BaseModel
    points: np.ndarray | None = None
    labels: np.ndarray | None = None
    depth: DepthObject | None = None
    #: An uploaded mesh: (vertices (V, 3) float64, faces (F, 3) int64), request units; else None.
    mesh: tuple[np.ndarray, np.ndarray] | None = None


async def read_body(
    request: Request, json_model: type[BaseModel], upload_model: type[BaseModel], settings: Settings
) -> Body:
    ctype = _content_type(request)
    if ctype in JSON_TYPES:
        raw = await request.body()
        # Parsing 50,000 points takes tens of ms: off the event loop, which serves everyone.
        opts = await asyncio.to_thread(_validated, raw, json_model)
        for name in ("intrinsics", "depth_units"):
            if getattr(opts, name, None) is not None:
                raise InputError(
                    f"{name} goes with a depth image, which is uploaded as the multipart field 'depth'", name
                )
        return Body(opts)
    if ctype == "multipart/form-data":
        return await _read_upload(request, upload_model, settings)
    raise UnsupportedMediaType(
        f"unsupported content type {ctype!r}: send application/json or multipart/form-data", "content-type"
    )


async def _read_upload(request: Request, model: type[BaseModel], settings: Settings):
    form = await request.form(max_files=3, max_fields=32, max_part_size=settings.max_body_bytes)
    options: dict = {}
    upload, cmap_part, depth_part, mask_part = None, None, None, None
    for key, value in form.multi_items():
        if key == "file":
            if upload is not None:
                raise InputError("send one file", "file")
            upload = value
        elif key == "depth" and isinstance(value, UploadFile):
            depth_part = value
        elif key == "mask" and isinstance(value, UploadFile):
            mask_part = value
        elif key == "contact_map":
            cmap_part = value
        elif key == "options":
            if isinstance(value, UploadFile):
                value = (await value.read()).decode("utf-8", "replace")
            try:
                extra = json.loads(value)
            except json.JSONDecodeError as exc:
                raise InputError(f"the options field is not valid JSON ({exc})", "options") from None
            if not isinstance(extra, dict):
                raise InputError("the options field must be a JSON object", "options")
            options.update(extra)
        elif isinstance(value, UploadFile):
            raise InputError(f"unexpected file field {key!r}; the cloud or mesh goes in 'file'", key)
        else:
            options[key] = _form_value(value)
    opts = model.model_validate(options)
    if depth_part is not None:
        if upload is not None:
            raise InputError("send a cloud or mesh ('file') or a depth image ('depth'), not both", "depth")
        depth = await _depth_object(depth_part, mask_part, opts)
        labels = None if cmap_part is None else await _labels_from_part(cmap_part)
        return Body(opts, depth.points, labels, depth)
    if mask_part is not None:
        raise InputError("a mask goes with a depth image ('depth')", "mask")
    if getattr(opts, "intrinsics", None) is not None:
        raise InputError("intrinsics go with a depth image ('depth')", "intrinsics")
    if not isinstance(upload, UploadFile):
        raise InputError("a multipart request needs the cloud or mesh as the 'file' field, or a 'depth' image", "file")
    data = await upload.read()
    suffix = PurePath(upload.filename or "").suffix.lower()
    if suffix not in UPLOAD_SUFFIXES:
        raise InputError(
            f"file {upload.filename!r}: name it with one of {', '.join(UPLOAD_SUFFIXES)} so its type is known", "file"
        )
    seed = int(getattr(opts, "seed", 0))
    points, mesh = await asyncio.to_thread(_cloud_from_upload, data, suffix, settings, seed)
    labels = None
    if cmap_part is not None:
        labels = await _labels_from_part(cmap_part)
    return Body(opts, points, labels, mesh=mesh)


async def _depth_object(depth_part: UploadFile, mask_part: UploadFile | None, opts) -> DepthObject:
    if getattr(opts, "intrinsics", None) is None:
        raise InputError("a depth image needs the camera's intrinsics: {fx, fy, cx, cy} in pixels", "intrinsics")
    if getattr(opts, "units", "m") != "m":
        raise InputError("a depth image's points are in metres in the camera's frame: leave units out", "units")
    data = await depth_part.read()
    mask = None if mask_part is None else await mask_part.read()
    mask_name = "" if mask_part is None else mask_part.filename or ""
    seed = int(getattr(opts, "seed", 0))
    intr = opts.intrinsics.model_dump()
    name = depth_part.filename or ""
    return await asyncio.to_thread(read_object, data, name, intr, mask, mask_name, opts.depth_units, seed)


def _form_value(text: str):
    """A form field is JSON if it parses as JSON, else the text itself (so units=mm works)."""
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


async def _labels_from_part(part) -> np.ndarray:
    if isinstance(part, UploadFile):
        return load_labels(await part.read())
    try:
        values = json.loads(part)
    except json.JSONDecodeError:
        raise InputError("contact_map must be a .npy file or a JSON list of labels", "contact_map") from None
    if not isinstance(values, list) or not all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        raise InputError("contact_map must be a JSON list of integer labels 0..5", "contact_map")
    return labels_array(values)


def _cloud_from_upload(data: bytes, suffix: str, settings: Settings, seed: int):
    """(points (N, 3), the mesh's (vertices, faces) or None for a cloud)."""
    if not data:
        raise InputError("the uploaded file is empty", "file")
    if suffix == ".npy":
        return load_npy(data, field="file"), None
    mesh = load_mesh(data, suffix, field="file")
    if len(mesh.faces) > settings.max_mesh_faces:
        raise InputError(
            f"the mesh has {len(mesh.faces)} faces; this service takes at most {settings.max_mesh_faces}", "file"
        )
    surface = (np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64))
    return sample_mesh(mesh, settings.mesh_samples, seed), surface


def upload_schema(options_model: type[BaseModel]) -> dict:
    """The multipart form as OpenAPI describes it."""
    return {
        "type": "object",
        "properties": {
            "file": {
                "type": "string",
                "format": "binary",
                "description": f"the cloud (.npy, N x 3) or a mesh ({' '.join(MESH_SUFFIXES)}); or send 'depth'",
            },
            "depth": {
                "type": "string",
                "format": "binary",
                "description": "a depth image instead of 'file': a 16-bit .png in millimetres or a float32 .npy in "
                "metres, with the 'intrinsics' option; the result is in the camera's frame, metres",
            },
            "mask": {"type": "string", "format": "binary", "description": "optional, with 'depth': non-zero = object"},
            "contact_map": {"type": "string", "format": "binary", "description": "optional .npy of N labels"},
            "options": {"type": "string", "description": f"JSON object with fields of {options_model.__name__}"},
        },
    }
