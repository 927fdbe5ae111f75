"""``graingrasp grasp`` and ``graingrasp contact-maps``: in this process, or on a service with
``--server URL`` (through the Python client; ``grpc://host:port`` for the gRPC API). The output
file is the same every way: the
service's result JSON (MANO parameters, hand model, contact map, ranked candidates, timings,
notes, the chosen hand's vertices and keypoints)."""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from model.errors import InputError

from ..errors import RemoteError
from ..settings import Settings
from .options import (
    client,
    depth_object,
    local_pipeline,
    local_spec,
    over_grpc,
    parse_finger_weights,
    parse_numbers,
    pipeline_hands,
    regions,
    remote_options,
    scene_options,
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("grasp", help="generate a grasp for an object mesh or .npy cloud")
    p.add_argument(
        "input",
        help="mesh (.obj .ply .stl .glb, sampled to --points), .npy (N, 3) cloud, or with --intrinsics a depth "
        "image (16-bit .png in mm, float32 .npy in m); a folder or a glob grasps every mesh and .npy in it, "
        "--out naming the results' folder (resumable: inputs with a result are skipped)",
    )
    src = p.add_mutually_exclusive_group()
    src.add_argument("--contact-map", help=".npy of N labels (0 none, 1 thumb .. 5 pinky): optimization only")
    src.add_argument(
        "--maps",
        choices=["auto", "cvae", "geometric"],
        default="auto",
        help="where the contact map comes from: 'auto' (default: the source that measures better on real objects "
        "for this kind of input, see model/map_choice.py), the CVAE (shipped weights) or the geometric proposer",
    )
    p.add_argument("--cvae", default="shipped", help="CVAE weights: 'shipped' or a path")
    p.add_argument("--classifier", default="shipped", help="classifier weights for E_net: 'shipped', a path, or 'none'")
    p.add_argument("--finger-weights", default="1,1,1,1,1", help="T,I,M,R,P weights on E_dis (0 drops a finger)")
    p.add_argument(
        "--n-samples",
        type=int,
        default=None,
        help="contact maps drawn, each optimized (default: --n-grasps, 1; with 1 and a whole cloud, a second "
        "where the first gives no natural grasp)",
    )
    p.add_argument(
        "--n-grasps",
        type=int,
        default=1,
        help="up to K distinct grasps (mean fingertip distance >= 2 cm), best first; --hand-obj writes each",
    )
    p.add_argument("--directions", type=int, default=6)
    p.add_argument("--iterations", type=int, default=300)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--threads",
        type=int,
        default=None,
        help="torch threads (default: the cores other processes leave free, at least 1)",
    )
    p.add_argument("--units", choices=["m", "cm", "mm"], default="m", help="units of the input")
    p.add_argument("--points", type=int, default=3000, help="surface samples taken from a mesh")
    p.add_argument(
        "--model",
        default=None,
        help="hand model: 'builtin' or a MANO_RIGHT.pkl path; with --hand left a MANO_LEFT.pkl path",
    )
    p.add_argument("--out", required=True, help="result JSON path (with a folder or glob: the results' folder)")
    p.add_argument("--hand-obj", default=None, help="also write the chosen hand as an OBJ (input units)")
    p.add_argument(
        "--format",
        choices=["json", "npz"],
        default="json",
        help="with a folder or glob: npz also writes each input's MANO parameters as smplx/manopth load them",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="with a folder or glob: parallel grasps (local processes, default one per core; with --server 2)",
    )
    p.add_argument(
        "--evaluate",
        action="store_true",
        help="with a mesh input: the paper's metrics, the six-direction hold test and force closure of each grasp",
    )
    _scene_flags(p)
    _depth_flags(p)
    _control_flags(p)
    p.add_argument(
        "--support-plane",
        default=None,
        help="nx,ny,nz,px,py,pz: the table the object stands on (normal towards the object), input units",
    )
    _remote_flags(p)
    p.set_defaults(func=cmd_grasp)

    m = sub.add_parser("contact-maps", help="per-fingertip contact maps of an object mesh or .npy cloud")
    m.add_argument("input", help="mesh (.obj .ply .stl .glb, sampled to --points) or .npy (N, 3) cloud")
    m.add_argument("--n-samples", type=int, default=1, help="CVAE draws of z, one map each")
    m.add_argument("--seed", type=int, default=0)
    m.add_argument("--units", choices=["m", "cm", "mm"], default="m")
    m.add_argument("--points", type=int, default=3000, help="surface samples taken from a mesh")
    m.add_argument("--cvae", default="shipped", help="CVAE weights: 'shipped' or a path")
    m.add_argument("--out", required=True, help="JSON path: labels (n_samples, N), fingers, source, seed, notes")
    _scene_flags(m)
    _depth_flags(m)
    _control_flags(m)
    _remote_flags(m)
    m.set_defaults(func=cmd_contact_maps)


def _scene_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--camera", default=None, help="x,y,z: where a one-sided cloud was seen from (its frame and units)")
    p.add_argument(
        "--keep-outliers",
        dest="remove_outliers",
        action="store_false",
        help="grasp every point (by default stray points are dropped, and a note says how many)",
    )


def _control_flags(p: argparse.ArgumentParser) -> None:
    forms = "box:x0,y0,z0,x1,y1,z1, sphere:cx,cy,cz,r or a .npy of one boolean per point (input frame and units)"
    p.add_argument("--contact-region", default=None, help=f"fingertips touch inside it only: {forms}")
    p.add_argument("--avoid-region", default=None, help=f"the hand keeps 5 mm from it: {forms}")
    p.add_argument(
        "--hand",
        choices=["right", "left"],
        default="right",
        help="left: the right hand mirrored (or --model / $GRAINGRASP_MANO_LEFT_MODEL's MANO_LEFT.pkl)",
    )


def _depth_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--intrinsics",
        default=None,
        help="fx,fy,cx,cy (pixels): the input is a depth image; the result is in the camera's frame, metres",
    )
    p.add_argument("--mask", default=None, help="with --intrinsics: a .png or .npy, non-zero on the object")
    p.add_argument("--depth-units", choices=["mm", "m"], default=None, help="default: mm for a .png, m for a .npy")


def _remote_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--server",
        default=None,
        help="run on a GrainGrasp service at this URL instead of in-process "
        "(http://host:8000, or grpc://host:50051 for its gRPC API)",
    )
    p.add_argument(
        "--api-key",
        default=os.environ.get("GRAINGRASP_API_KEY"),
        help="API key for --server (default $GRAINGRASP_API_KEY)",
    )
    p.add_argument("--timeout", type=float, default=None, help="seconds to wait for the server's job")


def _bar(desc: str):
    """A tqdm bar fed with fractions, opened on the first report so input errors print alone."""
    from tqdm import tqdm

    bars: list = []

    def update(fraction: float) -> None:
        if not bars:
            bars.append(tqdm(total=100, desc=desc, unit="%", leave=False))
        bars[0].n = round(100 * fraction)
        bars[0].refresh()

    def close() -> None:
        for b in bars:
            b.close()

    return update, close


def cmd_grasp(args: argparse.Namespace) -> int:
    from model.io.cloud import load_labels

    t0 = time.perf_counter()
    fw = parse_finger_weights(args.finger_weights)
    labels = load_labels(Path(args.contact_map).read_bytes()) if args.contact_map else None
    if labels is not None and args.n_samples not in (None, 1):
        raise InputError("--n-samples draws maps from the CVAE: leave it out with --contact-map", "n_samples")
    # More grasps need more candidates: one map per grasp unless told otherwise.
    args.n_samples = args.n_samples or (1 if labels is not None else args.n_grasps)
    from .batch import is_batch, run_batch

    if is_batch(args.input):
        return run_batch(args)
    update, close = _bar("DCoG")
    try:
        if args.server:
            result, obj = _grasp_remote(args, labels, update)
        else:
            result, obj = _grasp_local(args, fw, labels, update)
    finally:
        close()
    result.setdefault("timings", {})["wall_s"] = time.perf_counter() - t0
    Path(args.out).write_text(json.dumps(result, indent=1))
    if args.hand_obj:
        Path(args.hand_obj).write_bytes(obj())
        for k in range(1, len(result.get("grasps") or ())):
            p = Path(args.hand_obj)
            Path(p.with_name(f"{p.stem}-{k}{p.suffix}")).write_bytes(obj(k))
    c = result["candidates"][0]
    print(
        f"wrote {args.out}: {len(result['candidates'])} candidates, chosen direction {c['direction']}, "
        f"E_pen {c['energies']['pen']:.3g}, optimize {result['timings']['optimize_s']:.1f} s, "
        f"map {result['contact_map']['source']}" + (f", job {result['job_id']} on {args.server}" if args.server else "")
    )
    for k, g in enumerate(result.get("grasps") or ()):
        e = g.get("evaluation")
        if e is not None:
            print(
                f"grasp {k}: success {e['success']} (volume {e['volume_cm3']:.2f} cm3, displacement "
                f"{e['displacement_cm']:.2f} cm), holds in {e['hold_directions']}/6 directions, strict "
                f"{e['strict_success']}, epsilon {e['epsilon']:.3f}"
            )
    for note in result["notes"]:
        print(f"note: {note}")
    return 0


def _grasp_local(args, fw, labels, update):
    import torch
    import trimesh

    from model.compute import DCOG_THREADS, free_threads

    from ..jobs.execute import run_grasp_job

    settings = Settings()
    torch.set_num_threads(args.threads or free_threads(most=DCOG_THREADS))
    depth = depth_object(args) if args.intrinsics else None
    spec = local_spec(args, args.input, fw, labels, settings, depth)  # option errors before any model loads
    pipe = local_pipeline(args, settings, labels)
    result = run_grasp_job(pipe, spec, lambda d, n: update(d / n), source=args.maps)
    faces = pipe.hand(args.hand).faces

    def obj(k: int | None = None) -> bytes:
        v = result["vertices"] if k is None else result["grasps"][k]["vertices"]
        return trimesh.Trimesh(v, faces, process=False).export(file_type="obj").encode()

    return result, obj


def _remote(call):
    """Run a client call; its errors become one-line RemoteErrors."""
    import httpx
    from graingrasp_client import GraspClientError

    try:
        return call()
    except GraspClientError as exc:
        raise RemoteError(str(exc)) from None
    except httpx.HTTPError as exc:
        raise RemoteError(f"could not talk to the server ({type(exc).__name__}: {exc})") from None


def _grasp_remote(args, labels, update):
    if args.maps != "auto" or args.cvae != "shipped" or args.classifier != "shipped" or args.model:
        raise InputError("--maps, --cvae, --classifier and --model are the server's settings with --server", "server")
    options = remote_options(args)
    gc = client(args)
    cloud = Path(args.input)
    if args.intrinsics:  # the server finds the object and its table
        from graingrasp_client.inputs import depth_input

        k = parse_numbers(args.intrinsics, 4, "--intrinsics", "intrinsics")
        cloud = depth_input(cloud, k, None if args.mask is None else Path(args.mask), args.depth_units)
    with gc:
        res = _remote(
            lambda: gc.grasp(
                cloud,
                **options,
                contact_map=labels,
                faces=over_grpc(args),
                timeout=args.timeout,
                progress=lambda f, job: update(f),
            )
        )
        meshes: dict[int | None, bytes] = {}
        for k in [None, *range(1, len(res.grasps))] if args.hand_obj else ():
            if over_grpc(args):  # gRPC has no mesh download: the OBJ is made from the result
                meshes[k] = res.to_obj(k).encode()
            else:
                meshes[k] = _remote(lambda k=k: gc.hand_mesh(res.job_id, "obj", grasp=k))
    # The in-process file has no faces (they are the hand model's); neither has this one.
    result = {k: v for k, v in res.to_dict().items() if k != "faces"}
    return result, lambda k=None: meshes.get(k, b"")


def cmd_contact_maps(args: argparse.Namespace) -> int:
    camera, _ = scene_options(args)
    contact, avoid = regions(args)
    if args.server:
        cloud = Path(args.input)
        if args.intrinsics:
            from graingrasp_client.inputs import depth_input

            k = parse_numbers(args.intrinsics, 4, "--intrinsics", "intrinsics")
            cloud = depth_input(cloud, k, None if args.mask is None else Path(args.mask), args.depth_units)
        gc = client(args)
        with gc:
            maps = _remote(
                lambda: gc.contact_maps(
                    cloud,
                    n_samples=args.n_samples,
                    seed=args.seed,
                    units=args.units,
                    camera=camera,
                    remove_outliers=args.remove_outliers,
                    contact_region=None if contact is None else contact.to_json(),
                    avoid_region=None if avoid is None else avoid.to_json(),
                    hand=args.hand,
                )
            )
        out = {
            "labels": maps.labels.tolist(),
            "fingers": list(maps.fingers),
            "source": maps.source,
            "seed": maps.seed,
            "notes": maps.notes,
            "hand_model": maps.hand_model,
        }
    else:
        from model.cloud_options import CloudOptions
        from model.hand.topology import FINGERS
        from model.io.cloud import load_cloud_file
        from model.pipeline import GraspPipeline

        from ..jobs.spec import scene_from

        settings = Settings()
        depth = depth_object(args) if args.intrinsics else None
        if depth is not None:
            points, camera = depth.points, depth.sensor(camera)[0]
        else:
            points, _ = load_cloud_file(args.input, n=args.points, seed=args.seed)
        right, left = pipeline_hands(args, settings)
        pipe = GraspPipeline.from_weights(
            right, args.cvae, None, device=settings.device, left=left, shape_prior=settings.shape_prior
        )
        scene_from(camera).check(points, args.units)
        cloud = CloudOptions(scene_from(camera), contact, avoid, args.remove_outliers)
        maps = pipe.contact_maps(points, args.units, args.n_samples, args.seed, hand=args.hand, cloud=cloud)
        hand = pipe.hand(args.hand).identity()
        out = {
            "labels": maps.labels.astype(int).tolist(),
            "fingers": ["none", *FINGERS],
            "source": maps.source,
            "seed": maps.seed,
            "notes": ([] if depth is None else depth.notes) + maps.notes,
            "hand_model": hand,
        }
    Path(args.out).write_text(json.dumps(out))
    counts = [sum(1 for x in row if x) for row in out["labels"]]
    print(
        f"wrote {args.out}: {len(out['labels'])} map(s) of {len(out['labels'][0])} points, "
        f"{min(counts)}..{max(counts)} in contact, source {out['source']}"
    )
    return 0
