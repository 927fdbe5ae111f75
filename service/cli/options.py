"""What the grasp commands' flags mean: the job a file and the flags make, the pipeline they
name, their regions and scene, and the client of ``--server``. ``graingrasp grasp`` (one input)
and its batch mode (a folder or glob) share them."""

from __future__ import annotations

import argparse
from pathlib import Path

from model.errors import InputError

from ..errors import RemoteError
from ..settings import Settings


def regions(args: argparse.Namespace):
    """(contact, avoid) regions of the flags (:class:`model.contact.regions.PointRegion`), either None."""
    from model.contact.regions import PointRegion

    return tuple(
        None if text is None else PointRegion.parse(text, name)
        for text, name in ((args.contact_region, "contact_region"), (args.avoid_region, "avoid_region"))
    )


def pipeline_hands(args: argparse.Namespace, settings: Settings):
    """(right hand, left hand or None for the right mirrored): --model names the hand --hand picks."""
    from ..hand_models import cached_hand_asset

    model = getattr(args, "model", None)
    left_file = model if args.hand == "left" and model else settings.mano_left_model
    right = cached_hand_asset(settings.mano_model if args.hand == "left" else (model or settings.mano_model))
    return right, cached_hand_asset(left_file, "left") if left_file else None


def depth_object(args: argparse.Namespace):
    """The object in the depth image ``args.input`` (:func:`model.io.depth.object_from_depth`)."""
    from model.io.depth import read_object

    k = parse_numbers(args.intrinsics, 4, "--intrinsics", "intrinsics")
    mask = None if args.mask is None else Path(args.mask).read_bytes()
    data = Path(args.input).read_bytes()
    return read_object(data, args.input, k, mask, args.mask or "", args.depth_units, args.seed)


def parse_numbers(text: str | None, count: int, option: str, field: str) -> list[float] | None:
    """'a,b,c' -> [a, b, c] (None for None); InputError naming ``field`` otherwise."""
    if text is None:
        return None
    try:
        vals = [float(x) for x in text.split(",")]
    except ValueError:
        raise InputError(f"{option} must be {count} comma-separated numbers, got {text!r}", field) from None
    if len(vals) != count:
        raise InputError(f"{option} needs {count} numbers, got {len(vals)}", field)
    return vals


def scene_options(args: argparse.Namespace, depth=None) -> tuple[list[float] | None, dict | None]:
    """(camera, support plane {"normal", "point"}) from --camera and --support-plane; for a depth
    image (``depth``, its DepthObject) the camera at the origin and its table unless given."""
    camera = parse_numbers(args.camera, 3, "--camera", "camera")
    plane = parse_numbers(getattr(args, "support_plane", None), 6, "--support-plane", "support_plane")
    plane = None if plane is None else {"normal": plane[:3], "point": plane[3:]}
    return (camera, plane) if depth is None else depth.sensor(camera, plane)


def parse_finger_weights(text: str) -> tuple[float, float, float, float, float]:
    try:
        vals = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise InputError(
            f"--finger-weights must be 5 comma-separated numbers, got {text!r}", "finger_weights"
        ) from None
    if len(vals) != 5:
        raise InputError(f"--finger-weights needs 5 values (T,I,M,R,P), got {len(vals)}", "finger_weights")
    return vals  # type: ignore[return-value]


def local_spec(args, path, fw, labels, settings: Settings, depth=None):
    """The checked job for one input file (a mesh, a .npy, or the object of a depth image) with
    the command's options."""
    import numpy as np

    from model.io.cloud import load_cloud_file

    from ..jobs.spec import GraspSpec, ReturnOptions, check_grasp, scene_from

    mesh = None
    if depth is not None:
        points = depth.points
    else:
        points, surface = load_cloud_file(path, n=args.points, seed=args.seed)
        if surface is not None:
            mesh = (np.asarray(surface.vertices, dtype=np.float64), np.asarray(surface.faces, dtype=np.int64))
    contact, avoid = regions(args)
    spec = GraspSpec(
        points=points,
        units=args.units,
        contact_map=labels,
        n_samples=args.n_samples,
        finger_weights=fw,
        directions=args.directions,
        iterations=args.iterations,
        seed=args.seed,
        returns=ReturnOptions(vertices=True, joints=True),
        scene=scene_from(*scene_options(args, depth)),
        remove_outliers=args.remove_outliers,
        notes=() if depth is None else tuple(depth.notes),
        contact_region=contact,
        avoid_region=avoid,
        hand=args.hand,
        n_grasps=args.n_grasps,
        evaluate=args.evaluate,
        mesh=mesh if args.evaluate else None,
    )
    return check_grasp(spec, settings)


def local_pipeline(args, settings: Settings, labels=None):
    """The pipeline the command's --model, --cvae, --classifier and --maps name."""
    from model.pipeline import GraspPipeline

    right, left = pipeline_hands(args, settings)
    cvae = args.cvae if args.maps in ("auto", "cvae") and labels is None else None
    return GraspPipeline.from_weights(
        right, cvae, args.classifier, device=settings.device, left=left, shape_prior=settings.shape_prior
    )


def remote_options(args: argparse.Namespace) -> dict:
    """The SDK's grasp options (:class:`graingrasp_client.GraspOptions`' fields) that the grasp
    command's flags give, for a job sent to ``--server``: the hand's vertices and joints come back,
    its faces only where the caller asks."""
    camera, plane = scene_options(args)
    contact, avoid = (None if r is None else r.to_json() for r in regions(args))
    return {
        "units": args.units,
        "n_samples": args.n_samples,
        "finger_weights": list(parse_finger_weights(args.finger_weights)),
        "directions": args.directions,
        "iterations": args.iterations,
        "seed": args.seed,
        "vertices": True,
        "joints": True,
        "camera": camera,
        "support_plane": plane,
        "remove_outliers": args.remove_outliers,
        "contact_region": contact,
        "avoid_region": avoid,
        "hand": args.hand,
        "n_grasps": args.n_grasps,
        "evaluate": args.evaluate or None,
    }


def client(args):
    try:
        from graingrasp_client import GraspClient, GraspClientError
    except ImportError:
        raise RemoteError("--server needs the client package: pip install clients/python") from None
    try:
        return GraspClient(args.server, api_key=args.api_key, transport="grpc" if over_grpc(args) else "http")
    except GraspClientError as exc:  # e.g. grpc:// without the client's grpc extra
        raise RemoteError(str(exc)) from None


def over_grpc(args) -> bool:
    return args.server.startswith("grpc://")
