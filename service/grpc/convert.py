"""Messages of ``graingrasp.v1`` to the service's objects and back.

Inbound, a request becomes what the HTTP API builds from its body: an (N, 3) float64 cloud in the
request's units and a :class:`~service.jobs.spec.GraspSpec` (checked afterwards by the same
:func:`~service.jobs.spec.check_grasp`). Unset ``optional`` fields take the HTTP API's defaults.
Outbound, a :class:`~service.jobs.base.JobView` becomes a ``Job`` whose result is trimmed to what
the request asked for, as :func:`service.api.schemas.job_out` does.

Errors the conversion finds are :class:`~model.errors.InputError` naming the proto field
(``cloud.file``, ``finger_weights.thumb``, ...).
"""

from __future__ import annotations

import math

import numpy as np

from model.dcog.scene import Scene
from model.errors import InputError
from model.hand.topology import FINGERS
from model.io.cloud import MESH_SUFFIXES, load_mesh, load_npy, sample_mesh
from model.io.depth import DepthObject, read_object
from model.pipeline import ContactMaps

from ..jobs.base import JobView
from ..jobs.spec import GraspSpec, ReturnOptions, region_from, scene_from
from ..settings import Settings
from . import graingrasp_pb2 as pb

#: Label -> finger name, as ContactMapsResponse.fingers lists them.
FINGER_NAMES = ("none", *FINGERS)
#: The HTTP API's bounds on what the settings do not limit.
MAX_SEED = 2**31 - 1
MAX_FINGER_WEIGHT = 100.0
FILE_FORMATS = ("npy", *(s[1:] for s in MESH_SUFFIXES))

#: Fields that the checks shared with HTTP name by their JSON names, as the proto names them.
PROTO_FIELDS = {
    "points": "cloud",
    "points_b64": "cloud",
    "units": "cloud.units",
    "wait": "wait_s",
    "depth": "cloud.depth",
    "mask": "cloud.depth.mask",
    "depth_units": "cloud.depth.depth_units",
}


def proto_field(name: str | None) -> str | None:
    if name and name.startswith("intrinsics"):
        return "cloud.depth." + name
    return PROTO_FIELDS.get(name, name) if name else name


_STATE = {
    name: pb.Job.State.Value(f"STATE_{name.upper()}")
    for name in ("queued", "running", "succeeded", "failed", "cancelled")
}


# ---------------------------------------------------------------- requests
def _opt(msg, name: str, default):
    """A proto3 ``optional`` field's value, or the HTTP default when the caller left it unset."""
    return getattr(msg, name) if msg.HasField(name) else default


def seed_of(msg) -> int:
    seed = _opt(msg, "seed", 0)
    if not 0 <= seed <= MAX_SEED:
        raise InputError(f"seed must be in 0..{MAX_SEED}, got {seed}", "seed")
    return int(seed)


def cloud_points(cloud: pb.Cloud, settings: Settings, seed: int) -> tuple[np.ndarray, str]:
    """(points (N, 3) float64 in ``units``, units). A mesh is sampled to ``settings.mesh_samples``
    points with ``seed``, so this can take a while on a large mesh: call it off the event loop."""
    points, units, _ = cloud_input(cloud, settings, seed)
    return points, units


def cloud_input(cloud: pb.Cloud, settings: Settings, seed: int) -> tuple[np.ndarray, str, DepthObject | None]:
    """cloud_points, and for a depth image the object found in it (its table plane, notes)."""
    points, units, depth, _ = cloud_input_mesh(cloud, settings, seed)
    return points, units, depth


def cloud_input_mesh(cloud: pb.Cloud, settings: Settings, seed: int):
    """cloud_input, and for a mesh file its (vertices, faces) in the cloud's units (else None)."""
    units = cloud.units or "m"
    source = cloud.WhichOneof("source")
    if source is None:
        raise InputError("the request has no cloud: set cloud.points, cloud.f32le, cloud.file or cloud.depth", "cloud")
    if source == "depth":
        if units != "m":
            raise InputError("a depth image's points are in metres in the camera's frame: leave units out", "units")
        found = _depth_object(cloud.depth, seed)
        return found.points, units, found, None
    if source == "file":
        points, mesh = _file_points(cloud.file, settings, seed)
        return points, units, None, mesh
    return (*_plain_points(cloud, source, settings, seed, units), None, None)


def _depth_object(d: pb.DepthImage, seed: int) -> DepthObject:
    if not d.HasField("intrinsics"):
        raise InputError("a depth image needs the camera's intrinsics: {fx, fy, cx, cy} in pixels", "intrinsics")
    k = d.intrinsics
    intr = {"fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy}
    mask_name = "mask." + (d.mask_format or "png").lstrip(".")
    return read_object(d.data, d.format, intr, d.mask or None, mask_name, d.depth_units or None, seed)


def _plain_points(cloud: pb.Cloud, source: str, settings: Settings, seed: int, units: str) -> tuple[np.ndarray, str]:
    if source == "points":
        xyz = cloud.points.xyz
        if len(xyz) % 3:
            raise InputError(f"cloud.points.xyz holds {len(xyz)} values, not a multiple of 3", "cloud.points.xyz")
        return np.asarray(xyz, dtype=np.float64).reshape(-1, 3), units
    if source == "f32le":
        raw = cloud.f32le
        if len(raw) % 12:
            raise InputError(
                f"cloud.f32le holds {len(raw)} bytes, not a multiple of 12 (3 float32 per point)", "cloud.f32le"
            )
        return np.frombuffer(raw, dtype="<f4").reshape(-1, 3).astype(np.float64), units
    raise AssertionError(f"unhandled cloud source {source}")


def _file_points(f: pb.MeshFile, settings: Settings, seed: int):
    """(points (N, 3), the mesh's (vertices, faces) or None for a .npy)."""
    fmt = f.format.lower().lstrip(".")
    if fmt not in FILE_FORMATS:
        raise InputError(
            f"cloud.file.format must be one of {', '.join(FILE_FORMATS)}, got {f.format!r}", "cloud.file.format"
        )
    if not f.data:
        raise InputError("cloud.file.data is empty", "cloud.file")
    if fmt == "npy":
        return load_npy(f.data, field="cloud.file"), None
    mesh = load_mesh(f.data, "." + fmt, field="cloud.file")
    if len(mesh.faces) > settings.max_mesh_faces:
        raise InputError(
            f"the mesh has {len(mesh.faces)} faces; this service takes at most {settings.max_mesh_faces}", "cloud.file"
        )
    surface = (np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64))
    return sample_mesh(mesh, settings.mesh_samples, seed), surface


def contact_maps_args(req: pb.ContactMapsRequest, settings: Settings) -> tuple[tuple, list[str]]:
    """((points (N, 3), units, n_samples, seed, camera or None, remove_outliers, contact region,
    avoid region, hand) for :meth:`Runtime.contact_maps`, which checks them; what reading a depth
    image found)."""
    seed = seed_of(req)
    points, units, depth = cloud_input(req.cloud, settings, seed)
    camera = _camera(req) if depth is None else depth.sensor(_camera(req))[0]
    args = (
        points,
        units,
        _opt(req, "n_samples", 1),
        seed,
        camera,
        _opt(req, "remove_outliers", True),
        region_of(req, "contact_region"),
        region_of(req, "avoid_region"),
        hand_of(req),
    )
    return args, [] if depth is None else list(depth.notes)


def region_of(req, name: str):
    """A request's Region field as the model's region, or None when unset."""
    if not req.HasField(name):
        return None
    r = getattr(req, name)
    shape = r.WhichOneof("shape")
    if shape is None:
        raise InputError(f"{name} is set but holds none of mask, box, sphere", name)
    if shape == "mask":
        return region_from({"mask": list(r.mask.inside)}, name)
    if shape == "box":
        return region_from({"box": {"min": list(r.box.min), "max": list(r.box.max)}}, name)
    return region_from({"sphere": {"center": list(r.sphere.center), "radius": r.sphere.radius}}, name)


def hand_of(req) -> str:
    hand = req.hand or "right"
    if hand not in ("right", "left"):
        raise InputError(f"hand must be 'right' or 'left', got {req.hand!r}", "hand")
    return hand


def _camera(req) -> list[float] | None:
    return list(req.camera) if len(req.camera) else None


def scene_of(req: pb.GraspRequest, depth: DepthObject | None = None) -> Scene:
    """The request's camera and support plane (unset: none; for a depth image its camera, the
    origin, and its fitted table); InputError naming the field."""
    plane, camera = None, _camera(req)
    if req.HasField("support_plane"):
        plane = {"normal": list(req.support_plane.normal), "point": list(req.support_plane.point)}
    if depth is not None:
        camera, plane = depth.sensor(camera, plane)
    return scene_from(camera, plane)


def finger_weights(fw: pb.FingerWeights) -> tuple[float, float, float, float, float]:
    """thumb..pinky; unset fingers 1.0. All zero is left to DCoGConfig, which says so."""
    out = []
    for name in FINGERS:
        w = _opt(fw, name, 1.0)
        if not 0.0 <= w <= MAX_FINGER_WEIGHT:  # also false for NaN
            raise InputError(
                f"finger_weights.{name} must be in 0..{MAX_FINGER_WEIGHT:g}, got {w}", f"finger_weights.{name}"
            )
        out.append(float(w))
    return tuple(out)  # type: ignore[return-value]


def grasp_spec(req: pb.GraspRequest, settings: Settings) -> GraspSpec:
    """The job a GraspRequest asks for, unchecked (check_grasp does that). Blocking for a mesh."""
    seed = seed_of(req)
    points, units, depth, mesh = cloud_input_mesh(req.cloud, settings, seed)
    cmap = np.asarray(req.contact_map, dtype=np.int64) if len(req.contact_map) else None
    r = req.returns
    n_grasps = _opt(req, "n_grasps", 1)
    return GraspSpec(
        points=points,
        units=units,
        contact_map=cmap,
        # More grasps need more candidates: one map per grasp unless the request says otherwise.
        n_samples=_opt(req, "n_samples", 1 if cmap is not None else n_grasps),
        finger_weights=finger_weights(req.finger_weights),
        directions=_opt(req, "directions", 6),
        iterations=_opt(req, "iterations", 300),
        seed=seed,
        returns=ReturnOptions(vertices=r.vertices, faces=r.faces, joints=r.joints, trajectory=r.trajectory),
        scene=scene_of(req, depth),
        remove_outliers=_opt(req, "remove_outliers", True),
        notes=() if depth is None else tuple(depth.notes),
        contact_region=region_of(req, "contact_region"),
        avoid_region=region_of(req, "avoid_region"),
        hand=hand_of(req),
        n_grasps=n_grasps,
        evaluate=req.evaluate,
        mesh=mesh if req.evaluate else None,
    )


def wait_of(req: pb.GraspRequest, settings: Settings) -> float:
    """Seconds Grasp waits for its job: ``wait_s``, or the service's longest when unset."""
    wait = _opt(req, "wait_s", settings.max_wait_s)
    if not (math.isfinite(wait) and 0 <= wait <= settings.max_wait_s):
        raise InputError(f"wait_s must be in 0..{settings.max_wait_s:g} s on this service, got {wait:g}", "wait_s")
    return float(wait)


# ---------------------------------------------------------------- responses
def contact_maps_message(maps: ContactMaps, hand: dict, input_notes: list[str] = ()) -> pb.ContactMapsResponse:
    """hand: the identity {"name", "hash", "side"} of the hand the maps are for."""
    return pb.ContactMapsResponse(
        maps=[pb.LabelMap(labels=row.tolist()) for row in np.asarray(maps.labels, dtype=np.int64)],
        fingers=FINGER_NAMES,
        source=maps.source,
        seed=int(maps.seed),
        notes=[*input_notes, *maps.notes],
        hand_model=pb.HandModel(**hand),
    )


def job_message(view: JobView, faces: np.ndarray) -> pb.Job:
    """The job as a message; ``faces`` (F, 3) of the service's hand, sent when the job asked for them."""
    job = pb.Job(
        id=view.id,
        kind=view.kind,
        state=_STATE[view.state],
        created_at=view.created,
        attempts=view.attempts,
        cancel_requested=view.cancel_requested,
    )
    if view.started is not None:
        job.started_at = view.started
    if view.finished is not None:
        job.finished_at = view.finished
    if view.progress is not None:
        done, total = view.progress
        job.progress.CopyFrom(pb.Progress(done=done, total=total, fraction=done / total if total else 0.0))
    if view.error is not None:
        e = view.error
        job.error.CopyFrom(pb.JobError(type=e["type"], detail=e["detail"], field=proto_field(e.get("field"))))
    if view.result is not None:
        job.result.CopyFrom(_result_message(view.returns.trim(view.result, faces)))
    return job


def _mano(d: dict) -> pb.Mano:
    return pb.Mano(global_orient=d["global_orient"], hand_pose=d["hand_pose"], betas=d["betas"], transl=d["transl"])


def _candidate(c: dict) -> pb.Candidate:
    msg = pb.Candidate(
        rank=c["rank"],
        sample=c["sample"],
        direction=c["direction"],
        mano=_mano(c["mano"]),
        energies=pb.Energies(**c["energies"]),
        penetrating_points=c["penetrating_points"],
        tip_distance_mm=pb.PerFinger(**c["tip_distance_mm"]),
    )
    if c["classifier_probability"] is not None:
        msg.classifier_probability = c["classifier_probability"]
    if c.get("hold_probability") is not None:
        msg.hold_probability = c["hold_probability"]
    if c.get("plane_clearance") is not None:
        msg.plane_clearance = c["plane_clearance"]
    if c.get("avoid_clearance") is not None:
        msg.avoid_clearance = c["avoid_clearance"]
    return msg


def _evaluation(e: dict) -> pb.Evaluation:
    return pb.Evaluation(**{k: v for k, v in e.items() if k != "protocol"})


def _flat(values, dtype) -> list:
    return np.asarray(values, dtype=dtype).ravel().tolist()


def _result_message(r: dict) -> pb.GraspResult:
    """A trimmed result (:meth:`service.jobs.spec.ReturnOptions.trim`) as a message."""
    cmap = r["contact_map"]
    msg = pb.GraspResult(
        hand_model=pb.HandModel(**r["hand_model"]),
        units=r["units"],
        mano_units=r["mano_units"],
        mano=_mano(r["mano"]),
        chosen=pb.Chosen(**r["chosen"]),
        candidates=[_candidate(c) for c in r["candidates"]],
        contact_map=pb.ContactMapUsed(labels=cmap["labels"], source=cmap["source"], sample=cmap["sample"]),
        contact_maps=[pb.LabelMap(labels=m) for m in r["contact_maps"] or ()],
        finger_weights=pb.PerFinger(**r["finger_weights"]),
        timings=r["timings"],
        notes=r["notes"],
    )
    if r.get("plane_clearance") is not None:
        msg.plane_clearance = r["plane_clearance"]
    if r.get("avoid_clearance") is not None:
        msg.avoid_clearance = r["avoid_clearance"]
    for g in r.get("grasps") or ():
        d = pb.DistinctGrasp(candidate=g["candidate"], grasp=_candidate(g))
        if g.get("vertices") is not None:
            d.vertices.extend(_flat(g["vertices"], np.float64))
        if g.get("evaluation") is not None:
            d.evaluation.CopyFrom(_evaluation(g["evaluation"]))
        msg.grasps.append(d)
    if r.get("evaluation") is not None:
        msg.evaluation.CopyFrom(_evaluation(r["evaluation"]))
    if r.get("diversity") is not None:
        msg.diversity.CopyFrom(pb.Diversity(**r["diversity"]))
    if r["vertices"] is not None:
        msg.vertices.extend(_flat(r["vertices"], np.float64))
    if r["joints"] is not None:
        msg.joints.extend(_flat(r["joints"], np.float64))
    if r["faces"] is not None:
        msg.faces.extend(_flat(r["faces"], np.int64))
    if r["trajectory"] is not None:
        t = np.asarray(r["trajectory"], dtype=np.float32)
        msg.trajectory.CopyFrom(pb.Trajectory(steps=t.shape[0], vertices=t.shape[1], xyz=t.ravel().tolist()))
    return msg
