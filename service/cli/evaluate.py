"""``graingrasp evaluate``: the paper's four metrics for one hand posed on one object mesh, and with
MANO parameters (``--mano``) the hand's naturalness (:mod:`model.evaluation.naturalness`)."""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from model.errors import InputError
from model.evaluation import EvaluationConfig, default_vhacd_cache_dir, displacement_spread, evaluate_grasp
from model.evaluation.hold import HOLD_DIRECTIONS

if TYPE_CHECKING:
    from model.dcog.generate import ManoParams
    from model.hand.asset import HandAsset

UNIT_SCALE = {"m": 1.0, "cm": 0.01, "mm": 0.001}
#: The keys of a --mano file and their lengths (:class:`model.dcog.generate.ManoParams`).
MANO_FIELDS = {"global_orient": 3, "hand_pose": 45, "betas": 10, "transl": 3}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "evaluate",
        help="penetration volume and depth, simulation displacement and success of one grasp",
        description="Evaluate a grasp under the paper's protocol (GraspTTA's metrics; success: volume < 5 cm3 "
        "and displacement < 2 cm). Both meshes are in one frame, gravity along +y.",
    )
    p.add_argument("--object", required=True, help="object mesh file (any format trimesh reads)")
    hand = p.add_mutually_exclusive_group(required=True)
    hand.add_argument(
        "--hand",
        help="posed hand mesh file, in the object's frame (no naturalness: its joint angles are unknown)",
    )
    hand.add_argument(
        "--mano",
        metavar="FILE",
        help="JSON of MANO parameters as a grasp result gives them (global_orient 3, hand_pose 45 absolute "
        "axis-angle, betas 10, transl 3; metres, the object's frame): poses --hand-model and also reports "
        "naturalness",
    )
    p.add_argument(
        "--hand-model",
        default="builtin",
        help="right hand model for --mano: 'builtin' (default) or a MANO_RIGHT.pkl / .npz path",
    )
    p.add_argument("--units", choices=tuple(UNIT_SCALE), default="m", help="units of the mesh files (default m)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument(
        "--spread", type=int, default=0, metavar="N", help="also rerun the drop N times with the hand jittered by 1 um"
    )
    p.add_argument(
        "--seed",
        type=int,
        default=0,
        help="seed of the --spread jitter and of naturalness's surface samples (default 0)",
    )
    p.add_argument(
        "--hold-test",
        action="store_true",
        help="also drop with gravity along +x, -x, +y, -y, +z and -z: hold_directions (0-6) and strict_success "
        "(volume < 5 cm3 and all six move < 2 cm); force closure (epsilon, mu 0.5) is always reported",
    )
    cache = p.add_mutually_exclusive_group()
    cache.add_argument("--cache-dir", default=None, help="V-HACD cache (default ~/.cache/graingrasp/vhacd)")
    cache.add_argument("--no-cache", action="store_true", help="decompose the object afresh and keep nothing")
    p.set_defaults(func=cmd_evaluate)


def load_mesh(path: str, units: str, field: str) -> tuple[np.ndarray, np.ndarray]:
    """A mesh file as ((V, 3) float64 metres, (F, 3) int64), vertices as stored (no processing)."""
    import trimesh

    f = Path(path)
    if not f.is_file():
        raise InputError(f"--{field}: mesh file not found: {f}", field=field)
    try:
        mesh = trimesh.load(f, force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise InputError(f"--{field}: cannot read {f} as a mesh ({type(exc).__name__}: {exc})", field=field) from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise InputError(f"--{field}: {f} holds no triangles", field=field)
    return np.asarray(mesh.vertices, dtype=np.float64) * UNIT_SCALE[units], np.asarray(mesh.faces, dtype=np.int64)


class PosedHand(NamedTuple):
    """The --hand-model posed by a --mano file: vertices (V, 3) metres in the object's frame, faces (F, 3)."""

    mano: ManoParams
    asset: HandAsset
    vertices: np.ndarray
    faces: np.ndarray


def load_mano(path: str) -> ManoParams:
    """A --mano JSON file as :class:`model.dcog.generate.ManoParams`; InputError naming the bad field."""
    from model.dcog.generate import ManoParams

    f = Path(path)
    if not f.is_file():
        raise InputError(f"--mano: file not found: {f}", field="mano")
    try:
        data = json.loads(f.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"--mano: {f.name} is not valid JSON ({exc})", field="mano") from None
    if not isinstance(data, dict):
        raise InputError(f"--mano: {f.name} must hold an object with {', '.join(MANO_FIELDS)}", field="mano")
    values = {}
    for key, size in MANO_FIELDS.items():
        if key not in data:
            raise InputError(f"--mano: {f.name} has no '{key}' ({size} numbers)", field=key)
        v = data[key]
        if not isinstance(v, list) or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
            raise InputError(f"--mano: '{key}' must be a list of {size} numbers", field=key)
        if len(v) != size:
            raise InputError(f"--mano: '{key}' must have {size} numbers, got {len(v)}", field=key)
        a = np.asarray(v, dtype=np.float64)
        if not np.all(np.isfinite(a)):
            raise InputError(f"--mano: '{key}' contains NaN or Inf", field=key)
        values[key] = a
    return ManoParams(**values)


def posed_hand(args: argparse.Namespace) -> PosedHand:
    """The --hand-model posed by the --mano file."""
    import torch

    from model.hand.layer import HandLayer

    from ..hand_models import cached_hand_asset

    mano = load_mano(args.mano)
    asset = cached_hand_asset(args.hand_model)
    params = {k: torch.as_tensor(getattr(mano, k))[None] for k in MANO_FIELDS}
    vertices = HandLayer(asset, dtype=torch.float64)(**params, return_normals=False).vertices[0].numpy()
    return PosedHand(mano, asset, vertices, asset.faces)


def config_from_args(args: argparse.Namespace) -> EvaluationConfig:
    cache = None if args.no_cache else Path(args.cache_dir) if args.cache_dir else default_vhacd_cache_dir()
    return EvaluationConfig(cache_dir=cache, hold_test=bool(getattr(args, "hold_test", False)))


def evaluate_files(args: argparse.Namespace) -> dict[str, Any]:
    """The report ``cmd_evaluate`` prints, as a JSON-ready dict."""
    if args.spread < 0:
        raise InputError(f"--spread must be >= 0, got {args.spread}", field="spread")
    ov, of = load_mesh(args.object, args.units, "object")
    posed = posed_hand(args) if args.mano is not None else None
    hv, hf = (posed.vertices, posed.faces) if posed is not None else load_mesh(args.hand, args.units, "hand")
    config = config_from_args(args)
    m = evaluate_grasp(hv, hf, ov, of, config=config)
    out: dict[str, Any] = {
        "volume_cm3": m.volume_cm3,
        "depth_cm": m.depth_cm,
        "displacement_cm": m.displacement_cm,
        "success": m.success,
        "epsilon": m.epsilon,
        "force_closure": m.force_closure,
        "details": {k: v for k, v in m.as_dict().items() if k not in ("volume_cm3", "depth_cm", "displacement_cm")},
        "protocol": config.protocol(),
    }
    for key in ("success", "epsilon", "force_closure", "hold_displacements_cm", "hold_directions", "strict_success"):
        del out["details"][key]
    if config.hold_test:
        out["hold_test"] = {
            "displacements_cm": dict(zip(HOLD_DIRECTIONS, m.hold_displacements_cm or (), strict=True)),
            "hold_directions": m.hold_directions,
            "strict_success": m.strict_success,
        }
    if args.spread:
        out["spread"] = asdict(displacement_spread(hv, hf, ov, of, config=config, n=args.spread, seed=args.seed))
    if posed is not None:
        from model.evaluation import naturalness_from_mano

        out["naturalness"] = naturalness_from_mano(posed.mano, posed.asset, ov, of, seed=args.seed).as_dict()
    return out


def cmd_evaluate(args: argparse.Namespace) -> int:
    r = evaluate_files(args)
    if args.json:
        print(json.dumps(r, indent=2))
        return 0
    print(f"     volume_cm3: {r['volume_cm3']:.3f}")
    print(f"       depth_cm: {r['depth_cm']:.3f}")
    print(f"displacement_cm: {r['displacement_cm']:.3f}")
    if "spread" in r:
        s = r["spread"]
        print(
            f"         spread: median {s['median_cm']:.3f}, min {s['min_cm']:.3f}, max {s['max_cm']:.3f} cm "
            f"over {len(s['displacements_cm'])} runs with the hand moved {s['jitter_m'] * 1e6:g} um"
        )
    print(f"        success: {r['success']}")
    mu = r["protocol"]["closure_friction"]
    print(f"        epsilon: {r['epsilon']:.4f} (force closure {r['force_closure']}, mu {mu})")
    if "hold_test" in r:
        h = r["hold_test"]
        moves = ", ".join(f"{k} {v:.2f}" for k, v in h["displacements_cm"].items())
        verdict = f"strict success {h['strict_success']}"
        print(f"      hold test: {h['hold_directions']}/6 hold ({moves} cm); {verdict}")
    if "naturalness" in r:
        n = r["naturalness"]
        fingers = ", ".join(f"{f} {s['state']}" for f, s in n["fingers"].items())
        print(f"        natural: {n['natural']}" + "".join(f"; {why}" for why in n["reasons"]))
        print(f"        fingers: {fingers}; thumb opposed {n['thumb_opposed']}; flat hand {n['flat_hand']}")
        print(
            f"   self_contact: {n['self_penetration_mm']:.1f} mm deep; joints up to {n['joint_excess_deg']:.0f} deg "
            "outside their range"
        )
    return 0
