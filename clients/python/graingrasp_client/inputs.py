"""Turning what a caller has into a request body: arrays as base64 float32 JSON, files and
meshes as multipart uploads (the server samples meshes to a cloud with its seed)."""

from __future__ import annotations

import base64
import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

MESH_SUFFIXES = (".obj", ".ply", ".stl", ".glb")
FINGER_ORDER = ("thumb", "index", "middle", "ring", "pinky")


@dataclass(frozen=True)
class GraspOptions:
    """A grasp request's options (None: the server's default). units: the cloud's ("m", "cm",
    "mm"); contact_map: (N,) labels 0..5 to grasp onto instead of drawing one; n_samples: maps
    drawn and grasped, the best answering; finger_weights: five values thumb..pinky or a dict by
    name; directions / iterations / seed: DCoG's; vertices / faces / joints / trajectory: what the
    result carries; camera: (x, y, z) where a one-sided cloud was seen from; support_plane:
    {"normal", "point"} or a (normal, point) pair, the table the object stands on (both in the
    cloud's frame and units); remove_outliers: drop stray points (the server drops them by
    default); contact_region / avoid_region: :func:`region` forms (a boolean mask per point, a
    box {"min", "max"}, a sphere {"center", "radius"}, or the JSON form itself); hand: "right" or
    "left"; n_grasps: up to this many distinct grasps (``GraspResult.grasps``); evaluate: with a
    mesh, the paper's metrics, the six-direction hold test and force closure of each grasp."""

    units: str = "m"
    contact_map: object = None
    n_samples: int | None = None
    finger_weights: object = None
    directions: int | None = None
    iterations: int | None = None
    seed: int | None = None
    vertices: bool = True
    faces: bool = True
    joints: bool = False
    trajectory: bool = False
    camera: object = None
    support_plane: object = None
    remove_outliers: bool | None = None
    contact_region: object = None
    avoid_region: object = None
    hand: str | None = None
    n_grasps: int | None = None
    evaluate: bool | None = None

    def body(self) -> dict:
        """The options as the service's JSON fields."""
        body: dict = {
            "units": self.units,
            "return": {
                "vertices": self.vertices,
                "faces": self.faces,
                "joints": self.joints,
                "trajectory": self.trajectory,
            },
        }
        for k in ("n_samples", "directions", "iterations", "seed", "n_grasps"):
            if getattr(self, k) is not None:
                body[k] = int(getattr(self, k))
        if self.finger_weights is not None:
            weights = self.finger_weights
            if not isinstance(weights, dict):
                vals = list(weights)
                if len(vals) != 5:
                    raise ValueError(f"finger_weights needs 5 values (thumb..pinky) or a dict, got {len(vals)}")
                weights = dict(zip(FINGER_ORDER, vals))  # noqa: B905 (length checked; 3.9 has no strict=)
            body["finger_weights"] = {k: float(v) for k, v in weights.items()}
        if self.contact_map is not None:
            body["contact_map"] = np.asarray(self.contact_map).astype(int).tolist()
        body.update(_scene(self.camera, self.support_plane, self.remove_outliers))
        body.update(_controls(self.contact_region, self.avoid_region, self.hand))
        if self.evaluate is not None:
            body["evaluate"] = bool(self.evaluate)
        return body


@dataclass(frozen=True)
class MapOptions:
    """A contact-map request's options: units of the cloud; n_samples: CVAE draws, one map each;
    seed; camera, remove_outliers, contact_region, avoid_region, hand as in :class:`GraspOptions`."""

    units: str = "m"
    n_samples: int = 1
    seed: int = 0
    camera: object = None
    remove_outliers: bool | None = None
    contact_region: object = None
    avoid_region: object = None
    hand: str | None = None

    def body(self) -> dict:
        """The options as the service's JSON fields."""
        return {
            "units": self.units,
            "n_samples": int(self.n_samples),
            "seed": int(self.seed),
            **_scene(self.camera, None, self.remove_outliers),
            **_controls(self.contact_region, self.avoid_region, self.hand),
        }


def region(value) -> dict:
    """A region as the service's JSON form: a boolean array (one per point), {"min", "max"} (a
    box), {"center", "radius"} (a sphere), or already {"mask"|"box"|"sphere": ...}; in the
    cloud's frame and units."""
    if isinstance(value, dict):
        if set(value) <= {"mask", "box", "sphere"} and len(value) == 1:
            key, body = next(iter(value.items()))
            return {"mask": [bool(x) for x in np.asarray(body).ravel()]} if key == "mask" else {key: body}
        if set(value) == {"min", "max"}:
            return {"box": {"min": _vec3(value["min"], "box.min"), "max": _vec3(value["max"], "box.max")}}
        if set(value) == {"center", "radius"}:
            return {"sphere": {"center": _vec3(value["center"], "sphere.center"), "radius": float(value["radius"])}}
        raise ValueError(f"a region is a mask, {{min, max}} or {{center, radius}}; got keys {sorted(value)}")
    m = np.asarray(value)
    if m.ndim != 1 or m.dtype != bool:
        raise ValueError(f"a region given as an array is one boolean per point, got {m.dtype} {m.shape}")
    return {"mask": m.tolist()}


def _controls(contact_region, avoid_region, hand) -> dict:
    out: dict = {}
    if contact_region is not None:
        out["contact_region"] = region(contact_region)
    if avoid_region is not None:
        out["avoid_region"] = region(avoid_region)
    if hand is not None:
        if hand not in ("right", "left"):
            raise ValueError(f"hand is 'right' or 'left', got {hand!r}")
        out["hand"] = hand
    return out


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


@dataclass(frozen=True)
class DepthInput:
    """One depth image as either transport sends it: data and format ("png": 16-bit millimetres,
    "npy": float32 metres), the camera's intrinsics {fx, fy, cx, cy} (pixels), an optional mask
    (bytes and format, non-zero = object) and the depth's units (None: the format's)."""

    data: bytes
    format: str
    intrinsics: dict
    mask: bytes | None = None
    mask_format: str = "png"
    depth_units: str | None = None


def _image_bytes(image, what: str) -> tuple[bytes, str]:
    """A .png / .npy path or an array -> (bytes, format); arrays go as .npy (integers as they are)."""
    if isinstance(image, (str, Path)):
        p = Path(image)
        if not p.is_file():
            raise FileNotFoundError(f"no such file: {p}")
        fmt = p.suffix.lower().lstrip(".")
        if fmt not in ("png", "npy"):
            raise ValueError(f"{p.name}: a {what} is a .png or a .npy")
        return p.read_bytes(), fmt
    buf = io.BytesIO()
    np.save(buf, np.asarray(image), allow_pickle=False)
    return buf.getvalue(), "npy"


def depth_input(depth, intrinsics, mask=None, depth_units: str | None = None) -> DepthInput:
    """depth: a 16-bit .png (mm) or float32 .npy (m) path, or an (H, W) array (float: metres,
    integers: millimetres); intrinsics: {fx, fy, cx, cy} or 4 numbers; mask: a path or an
    (H, W) array, non-zero on the object."""
    if not isinstance(intrinsics, dict):
        vals = [float(x) for x in intrinsics]
        if len(vals) != 4:
            raise ValueError(f"intrinsics needs fx, fy, cx, cy, got {len(vals)} values")
        intrinsics = dict(zip(("fx", "fy", "cx", "cy"), vals))  # noqa: B905 (length checked)
    if not isinstance(depth, (str, Path)):
        a = np.asarray(depth)
        if a.dtype.kind in "iu":  # a raw sensor frame in millimetres
            depth, depth_units = (a.astype(np.float32) / 1000.0), None
        else:
            depth = a.astype(np.float32)
    data, fmt = _image_bytes(depth, "depth image")
    mask_data, mask_fmt = (
        (None, "png")
        if mask is None
        else _image_bytes(np.asarray(mask).astype(np.uint8) if not isinstance(mask, (str, Path)) else mask, "mask")
    )
    return DepthInput(data, fmt, {k: float(v) for k, v in intrinsics.items()}, mask_data, mask_fmt, depth_units)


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
    """httpx keyword arguments: ``json=`` for arrays, ``files=`` + ``data=`` for files, meshes and
    depth images (:class:`DepthInput`)."""
    if isinstance(cloud, DepthInput):
        files = {"depth": (f"depth.{cloud.format}", cloud.data, "application/octet-stream")}
        if cloud.mask is not None:
            files["mask"] = (f"mask.{cloud.mask_format}", cloud.mask, "application/octet-stream")
        extra = {"intrinsics": cloud.intrinsics}
        if cloud.depth_units:
            extra["depth_units"] = cloud.depth_units
        data = {k: json.dumps(v) if not isinstance(v, str) else v for k, v in {**options, **extra}.items()}
        return {"files": files, "data": data}
    kind, value = cloud_source(cloud)
    if kind == "file":
        return _upload(*value, options)
    return {"json": dict(options, points_b64=base64.b64encode(value.astype("<f4").tobytes()).decode())}


def _upload(name: str, data: bytes, options: dict) -> dict:
    return {
        "files": {"file": (name, data, "application/octet-stream")},
        "data": {k: json.dumps(v) if not isinstance(v, str) else v for k, v in options.items()},
    }
