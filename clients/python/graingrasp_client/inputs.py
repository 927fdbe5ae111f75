"""Turning what a caller has into a request body: arrays as base64 float32 JSON, files and
meshes as multipart uploads (the server samples meshes to a cloud with its seed)."""

from __future__ import annotations

import base64
import json
from pathlib import Path

import numpy as np

MESH_SUFFIXES = (".obj", ".ply", ".stl", ".glb")
FINGER_ORDER = ("thumb", "index", "middle", "ring", "pinky")


def options_body(
    units: str = "m",
    contact_map=None,
    n_samples: int | None = None,
    finger_weights=None,
    directions: int | None = None,
    iterations: int | None = None,
    seed: int | None = None,
    vertices: bool = True,
    faces: bool = True,
    joints: bool = False,
    trajectory: bool = False,
    camera=None,
    support_plane=None,
    remove_outliers: bool | None = None,
) -> dict:
    """The grasp options as the service's JSON fields (None: the server's default). camera:
    (x, y, z) where a one-sided cloud was seen from; support_plane: {"normal", "point"} or a
    (normal, point) pair, the table the object stands on; both in the cloud's frame and units."""
    body: dict = {
        "units": units,
        "return": {"vertices": vertices, "faces": faces, "joints": joints, "trajectory": trajectory},
    }
    for k, v in (("n_samples", n_samples), ("directions", directions), ("iterations", iterations), ("seed", seed)):
        if v is not None:
            body[k] = int(v)
    if finger_weights is not None:
        if not isinstance(finger_weights, dict):
            vals = list(finger_weights)
            if len(vals) != 5:
                raise ValueError(f"finger_weights needs 5 values (thumb..pinky) or a dict, got {len(vals)}")
            finger_weights = dict(zip(FINGER_ORDER, vals))  # noqa: B905 (length checked; 3.9 has no strict=)
        body["finger_weights"] = {k: float(v) for k, v in finger_weights.items()}
    if contact_map is not None:
        body["contact_map"] = np.asarray(contact_map).astype(int).tolist()
    body.update(_scene(camera, support_plane, remove_outliers))
    return body


def maps_body(units: str, n_samples: int, seed: int, camera=None, remove_outliers: bool | None = None) -> dict:
    """The contact-map options as the service's JSON fields."""
    return {"units": units, "n_samples": int(n_samples), "seed": int(seed), **_scene(camera, None, remove_outliers)}


def _vec3(value, name: str) -> list[float]:
    v = np.asarray(value, dtype=np.float64).ravel()
    if v.shape != (3,):
        raise ValueError(f"{name} needs 3 numbers (x, y, z), got {v.size}")
    return v.tolist()


def _scene(camera, support_plane, remove_outliers) -> dict:
    out: dict = {}
    if camera is not None:
        out["camera"] = _vec3(camera, "camera")
    if support_plane is not None:
        normal, point = (
            (support_plane["normal"], support_plane["point"]) if isinstance(support_plane, dict) else support_plane
        )
        out["support_plane"] = {
            "normal": _vec3(normal, "support_plane.normal"),
            "point": _vec3(point, "support_plane.point"),
        }
    if remove_outliers is not None:
        out["remove_outliers"] = bool(remove_outliers)
    return out


def cloud_source(cloud) -> tuple[str, object]:
    """("points", (N, 3) float64) for an array, or ("file", (name, bytes)) for a .npy or mesh path or
    a trimesh.Trimesh (uploaded as PLY): what either transport sends."""
    if isinstance(cloud, (str, Path)):
        p = Path(cloud)
        if not p.is_file():
            raise FileNotFoundError(f"no such file: {p}")
        if p.suffix.lower() not in (".npy", *MESH_SUFFIXES):
            raise ValueError(f"{p.name}: expected .npy or one of {', '.join(MESH_SUFFIXES)}")
        return "file", (p.name, p.read_bytes())
    if hasattr(cloud, "faces") and hasattr(cloud, "export"):  # a trimesh.Trimesh, without importing trimesh
        return "file", ("mesh.ply", cloud.export(file_type="ply"))
    pts = np.asarray(cloud, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"a cloud must be (N, 3), got {pts.shape}")
    return "points", pts


def request_parts(cloud, options: dict) -> dict:
    """httpx keyword arguments: ``json=`` for arrays, ``files=`` + ``data=`` for files and meshes."""
    kind, value = cloud_source(cloud)
    if kind == "file":
        return _upload(*value, options)
    return {"json": dict(options, points_b64=base64.b64encode(value.astype("<f4").tobytes()).decode())}


def _upload(name: str, data: bytes, options: dict) -> dict:
    return {
        "files": {"file": (name, data, "application/octet-stream")},
        "data": {k: json.dumps(v) if not isinstance(v, str) else v for k, v in options.items()},
    }
