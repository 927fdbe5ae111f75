"""The gRPC transport: ``GraspClient(target, transport="grpc")`` speaks ``graingrasp.v1.GraspService``.

Needs the ``grpc`` extra (``pip install 'graingrasp-client[grpc]'``: grpcio and protobuf). The
messages come from ``graingrasp_pb2``, a byte-identical copy of the service's generated module
(``make proto`` writes both). Calls go through the channel's generic methods, so no generated
service stubs are needed.

Answers are turned into the JSON the HTTP API returns, so both transports give the same
:class:`~graingrasp_client.results.GraspResult`, and errors become the same typed exceptions
(INVALID_ARGUMENT is an :class:`InvalidInput` naming the proto field, and so on).
"""

from __future__ import annotations

import numpy as np

from .errors import GraspClientError, ProblemError, problem_error
from .inputs import FINGER_ORDER, DepthInput, cloud_source

try:
    import grpc
    from google.protobuf.message import DecodeError  # noqa: F401 (a protobuf install that works)

    from . import graingrasp_pb2 as pb
except ImportError as exc:  # pragma: no cover - exercised where the extra is missing
    raise GraspClientError(
        f"transport='grpc' needs the grpc extra: pip install 'graingrasp-client[grpc]' ({exc})"
    ) from None

SERVICE = "/graingrasp.v1.GraspService/"
KEY_METADATA = "x-api-key"
#: (response type, streams?) of each method.
METHODS = {
    "ContactMaps": (pb.ContactMapsResponse, False),
    "SubmitGrasp": (pb.Job, False),
    "GetJob": (pb.Job, False),
    "CancelJob": (pb.Job, False),
    "WatchJob": (pb.Job, True),
}
#: A status code -> the HTTP status whose typed error it becomes. CANCELLED comes from a server that
#: is stopping (the client never cancels a call itself), so it is as unavailable as a 503.
HTTP_STATUS = {
    grpc.StatusCode.INVALID_ARGUMENT: 422,
    grpc.StatusCode.NOT_FOUND: 404,
    grpc.StatusCode.FAILED_PRECONDITION: 409,
    grpc.StatusCode.UNAUTHENTICATED: 401,
    grpc.StatusCode.UNAVAILABLE: 503,
    grpc.StatusCode.CANCELLED: 503,
    grpc.StatusCode.DEADLINE_EXCEEDED: 504,
    grpc.StatusCode.UNIMPLEMENTED: 501,
}
#: Methods that change nothing on the server, so a call that may have reached it can be sent again.
IDEMPOTENT = frozenset({"ContactMaps", "GetJob", "CancelJob", "WatchJob"})
STATES = {
    pb.Job.State.Value(f"STATE_{s.upper()}"): s for s in ("queued", "running", "succeeded", "failed", "cancelled")
}


def target_of(url: str) -> str:
    """``host:port`` from ``host:port`` or ``grpc://host:port``."""
    return url.split("://", 1)[1].rstrip("/") if "://" in url else url.rstrip("/")


def metadata(api_key: str | None) -> tuple[tuple[str, str], ...]:
    return ((KEY_METADATA, api_key),) if api_key else ()


# ---------------------------------------------------------------- requests
def cloud_message(cloud, units: str) -> pb.Cloud:
    """A cloud (N, 3), a .npy or mesh path, a trimesh.Trimesh or a DepthInput as a ``Cloud``."""
    if isinstance(cloud, DepthInput):
        d = pb.DepthImage(data=cloud.data, format=cloud.format, intrinsics=pb.Intrinsics(**cloud.intrinsics))
        if cloud.mask is not None:
            d.mask, d.mask_format = cloud.mask, cloud.mask_format
        if cloud.depth_units:
            d.depth_units = cloud.depth_units
        return pb.Cloud(depth=d, units=units)
    kind, value = cloud_source(cloud)
    if kind == "points":
        return pb.Cloud(f32le=value.astype("<f4").tobytes(), units=units)
    name, data = value  # cloud_source has checked the suffix
    return pb.Cloud(file=pb.MeshFile(data=data, format=name.rsplit(".", 1)[-1].lower()), units=units)


def _put(req, name: str, value) -> None:
    """Set a field (a list extends a repeated one); a value its 32 or 64 bits can't hold is a
    ValueError naming the field."""
    try:
        if isinstance(value, list):
            getattr(req, name).extend(value)
        else:
            setattr(req, name, value)
    except ValueError as exc:
        raise ValueError(f"{name}: {exc} (the proto field is 32 or 64 bits)") from None


def contact_maps_request(cloud, body: dict) -> pb.ContactMapsRequest:
    """The request for ``MapOptions(...).body()``'s fields."""
    req = pb.ContactMapsRequest(cloud=cloud_message(cloud, body.get("units", "m")))
    for name in ("n_samples", "seed", "camera", "remove_outliers", "hand"):
        if name in body:
            _put(req, name, body[name])
    _regions(req, body)
    return req


def _regions(req, body: dict) -> None:
    for name in ("contact_region", "avoid_region"):
        if name not in body:
            continue
        kind, value = next(iter(body[name].items()))
        msg = getattr(req, name)
        if kind == "mask":
            msg.mask.inside.extend(value)
        elif kind == "box":
            msg.box.CopyFrom(pb.Region.Box(min=value["min"], max=value["max"]))
        else:
            msg.sphere.CopyFrom(pb.Region.Sphere(center=value["center"], radius=value["radius"]))


def grasp_request(cloud, body: dict) -> pb.GraspRequest:
    """The request for ``GraspOptions(...).body()``'s fields (the same options as over HTTP)."""
    req = pb.GraspRequest(cloud=cloud_message(cloud, body.get("units", "m")))
    for name in ("n_samples", "directions", "iterations", "seed", "contact_map"):
        if name in body:
            _put(req, name, body[name])
    if "finger_weights" in body:
        unknown = set(body["finger_weights"]) - set(FINGER_ORDER)
        if unknown:
            raise ValueError(f"finger_weights: unknown fingers {sorted(unknown)}; expected {', '.join(FINGER_ORDER)}")
        req.finger_weights.CopyFrom(pb.FingerWeights(**body["finger_weights"]))
    for name in ("camera", "remove_outliers", "hand", "n_grasps", "evaluate"):
        if name in body:
            _put(req, name, body[name])
    _regions(req, body)
    if "support_plane" in body:
        req.support_plane.CopyFrom(pb.SupportPlane(**body["support_plane"]))
    req.returns.CopyFrom(pb.ReturnFields(**body.get("return", {})))
    return req


# ---------------------------------------------------------------- answers, as the HTTP API's JSON
def contact_maps_json(r: pb.ContactMapsResponse) -> dict:
    return {
        "labels": [list(m.labels) for m in r.maps],
        "fingers": list(r.fingers),
        "source": r.source,
        "seed": r.seed,
        "notes": list(r.notes),
        "hand_model": _hand(r.hand_model),
    }


def _evaluation(e: pb.Evaluation) -> dict:
    names = ("success", "volume_cm3", "depth_cm", "displacement_cm", "strict_success", "hold_directions")
    out = {k: getattr(e, k) for k in names}
    out.update(hold_displacements_cm=dict(e.hold_displacements_cm), epsilon=e.epsilon, force_closure=e.force_closure)
    return out


def _hand(h: pb.HandModel) -> dict:
    return {"name": h.name, "hash": h.hash, "side": h.side or "right"}


def _mano(m: pb.Mano) -> dict:
    return {
        "global_orient": list(m.global_orient),
        "hand_pose": list(m.hand_pose),
        "betas": list(m.betas),
        "transl": list(m.transl),
    }


def _fingers(p: pb.PerFinger) -> dict:
    return {f: getattr(p, f) for f in FINGER_ORDER}


def _candidate(c: pb.Candidate) -> dict:
    e = c.energies
    return {
        "rank": c.rank,
        "sample": c.sample,
        "direction": c.direction,
        "mano": _mano(c.mano),
        "energies": {k: getattr(e, k) for k in ("dis", "dct", "dcf", "net", "pen", "limit", "scene")},
        "classifier_probability": c.classifier_probability if c.HasField("classifier_probability") else None,
        "hold_probability": c.hold_probability if c.HasField("hold_probability") else None,
        "penetrating_points": c.penetrating_points,
        "tip_distance_mm": _fingers(c.tip_distance_mm),
        "plane_clearance": c.plane_clearance if c.HasField("plane_clearance") else None,
        "avoid_clearance": c.avoid_clearance if c.HasField("avoid_clearance") else None,
    }


def result_json(r: pb.GraspResult) -> dict:
    def rows(values, width: int, dtype):
        return np.asarray(values, dtype=dtype).reshape(-1, width).tolist() if len(values) else None

    t = r.trajectory
    return {
        "hand_model": _hand(r.hand_model),
        "units": r.units,
        "mano_units": r.mano_units,
        "mano": _mano(r.mano),
        "chosen": {"sample": r.chosen.sample, "direction": r.chosen.direction},
        "candidates": [_candidate(c) for c in r.candidates],
        "contact_map": {
            "labels": list(r.contact_map.labels),
            "source": r.contact_map.source,
            "sample": r.contact_map.sample,
        },
        "contact_maps": [list(m.labels) for m in r.contact_maps] or None,
        "finger_weights": _fingers(r.finger_weights),
        "plane_clearance": r.plane_clearance if r.HasField("plane_clearance") else None,
        "avoid_clearance": r.avoid_clearance if r.HasField("avoid_clearance") else None,
        "grasps": [
            dict(_candidate(g.grasp), candidate=g.candidate, vertices=rows(g.vertices, 3, np.float64)) for g in r.grasps
        ]
        or None,
        "diversity": {k: getattr(r.diversity, k) for k in ("tip_spread", "cluster_entropy", "cluster_size")}
        if r.HasField("diversity")
        else None,
        "timings": dict(r.timings),
        "notes": list(r.notes),
        "vertices": rows(r.vertices, 3, np.float64),
        "faces": rows(r.faces, 3, np.int64),
        "joints": rows(r.joints, 3, np.float64),
        "trajectory": np.asarray(t.xyz, dtype=np.float32).reshape(t.steps, t.vertices, 3).tolist()
        if r.HasField("trajectory")
        else None,
    }


def job_json(j: pb.Job) -> dict:
    p, e = j.progress, j.error
    return {
        "id": j.id,
        "kind": j.kind,
        "state": STATES.get(j.state, "unknown"),
        "created_at": j.created_at,
        "started_at": j.started_at if j.HasField("started_at") else None,
        "finished_at": j.finished_at if j.HasField("finished_at") else None,
        "attempts": j.attempts,
        "progress": {"done": p.done, "total": p.total, "fraction": p.fraction} if j.HasField("progress") else None,
        "cancel_requested": j.cancel_requested,
        "error": {"type": e.type, "detail": e.detail, "field": e.field if e.HasField("field") else None}
        if j.HasField("error")
        else None,
        "result": result_json(j.result) if j.HasField("result") else None,
    }


# ---------------------------------------------------------------- errors
def retry_after(exc: grpc.RpcError) -> float | None:
    """The server's hint (trailing ``retry-after``) when the queue is full or it is not ready."""
    try:
        return float(dict(exc.trailing_metadata() or ())["retry-after"])
    except (KeyError, ValueError, TypeError):
        return None


def http_status(exc: grpc.RpcError) -> int:
    """The HTTP status of the equivalent answer."""
    if exc.code() == grpc.StatusCode.RESOURCE_EXHAUSTED:
        # The queue is full (with a retry-after) or the message was too large.
        return 429 if retry_after(exc) is not None else 413
    return HTTP_STATUS.get(exc.code(), 500)


def may_retry(method: str, exc: grpc.RpcError) -> bool:
    """Whether the failed call may be sent again.

    The server's own refusals (a full queue, not ready: both carry ``retry-after``) created no job
    and are retried for every method. A bare UNAVAILABLE (no trailers) or a CANCELLED may mean the
    call never arrived, or that the server went away after taking it: only idempotent methods are
    sent again, so a retried submit never makes a second job (that answer is raised as Unavailable)."""
    if http_status(exc) not in (429, 503):
        return False
    return retry_after(exc) is not None or method in IDEMPOTENT


def error_of(exc: grpc.RpcError):
    """The typed error for a failed call, carrying the status's details as problem details."""
    code, details = exc.code(), exc.details() or ""
    field = dict(exc.trailing_metadata() or ()).get("field")
    detail = details[len(field) + 2 :] if field and details.startswith(f"{field}: ") else details
    if code == grpc.StatusCode.UNIMPLEMENTED:
        detail = f"the server has no such method (not a GrainGrasp service, or another version): {detail}"
    problem = {"title": code.name, "detail": detail or code.name, "field": field, "grpc_code": code.name}
    status = http_status(exc)
    if status == 501:
        return ProblemError(status, problem)
    return problem_error(status, problem, retry_after(exc))
