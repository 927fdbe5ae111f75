"""``graingrasp hand info`` and ``graingrasp hand render``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from model.hand.asset import HandAsset
from model.hand.limits import AXES, joint_limits_deg
from model.hand.measure import measure_hand
from model.hand.regions import HandRegions, hand_regions
from model.hand.topology import FINGERS

from ..settings import Settings


def _add_model_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--model",
        default=None,
        help="'builtin' or a path to MANO_RIGHT.pkl / .npz (default: $GRAINGRASP_MANO_MODEL or builtin)",
    )
    p.add_argument(
        "--tip-regions", default=None, help="JSON {finger: [vertex ids]} replacing the automatic tip regions"
    )
    p.add_argument("--finger-regions", default=None, help="JSON {finger: [vertex ids]} replacing the finger regions")


def register(sub: argparse._SubParsersAction) -> None:
    hp = sub.add_parser("hand", help="inspect hand models")
    hsub = hp.add_subparsers(dest="hand_command", required=True)
    info = hsub.add_parser("info", help="print a hand model's name, hash, size and regions")
    _add_model_args(info)
    info.add_argument("--json", action="store_true", help="print JSON")
    info.add_argument("--self-penetration", action="store_true", help="also measure a closed fist (a few seconds)")
    info.set_defaults(func=cmd_info)
    render = hsub.add_parser("render", help="write PNGs of the rest pose and a fist with regions coloured")
    _add_model_args(render)
    render.add_argument("--out", required=True, help="output directory")
    render.set_defaults(func=cmd_render)


def _load(args: argparse.Namespace) -> tuple[HandAsset, HandRegions]:
    from ..hand_models import cached_hand_asset

    spec = args.model or Settings().mano_model
    asset = cached_hand_asset(spec)
    return asset, hand_regions(asset, args.tip_regions, args.finger_regions)


def hand_info(asset: HandAsset, regions: HandRegions, self_pen: bool = False) -> dict:
    m = measure_hand(asset)
    lim = joint_limits_deg()
    info = {
        **asset.identity(),
        "source": asset.source,
        "vertices": asset.num_vertices,
        "faces": int(len(asset.faces)),
        "joints": asset.num_joints,
        "watertight": m.watertight,
        "length_cm": round(m.length_cm, 2),
        "breadth_cm": round(m.breadth_cm, 2),
        "volume_cm3": round(m.volume_cm3, 1),
        "regions": regions.counts(),
        "region_source": regions.source,
        "tip_vertex_ids": {f: int(i) for f, i in zip(FINGERS, asset.tip_vertex_ids, strict=True)},
        "joint_limits_deg": {
            str(j): {ax: [float(lim[j - 1, k, 0]), float(lim[j - 1, k, 1])] for k, ax in enumerate(AXES)}
            for j in range(1, 16)
        },
    }
    if self_pen:
        import torch

        from model.hand.layer import HandLayer
        from model.hand.poses import fist_pose
        from model.hand.self_contact import self_penetration

        layer = HandLayer(asset, dtype=torch.float64)
        out = layer(hand_pose=torch.as_tensor(fist_pose(asset))[None])
        sp = self_penetration(out.vertices[0].numpy(), asset.faces, out.normals[0].numpy())
        info["fist_self_penetration"] = {
            "vertices": sp.count,
            "fraction": round(sp.fraction, 4),
            "max_depth_mm": round(sp.max_depth_m * 1e3, 2),
            "mean_depth_mm": round(sp.mean_depth_m * 1e3, 2),
        }
    return info


def cmd_info(args: argparse.Namespace) -> int:
    asset, regions = _load(args)
    info = hand_info(asset, regions, args.self_penetration)
    if args.json:
        print(json.dumps(info, indent=2))
    else:
        for k in ("name", "hash", "vertices", "faces", "watertight", "length_cm", "breadth_cm", "volume_cm3"):
            print(f"{k:>11}: {info[k]}")
        for f, c in info["regions"].items():
            print(f"{f:>11}: tip {c['tip']} vertices, finger {c['finger']} vertices")
    return 0


def render_hand_pictures(asset: HandAsset, regions: HandRegions, out_dir: Path) -> list[Path]:
    import torch

    from model.hand.layer import HandLayer
    from model.hand.poses import fist_pose, pregrasp_pose
    from model.hand.render import region_vertex_colors, render_mesh

    layer = HandLayer(asset, dtype=torch.float64)
    colors = region_vertex_colors(asset.num_vertices, regions.tips, regions.fingers)
    views = ((90, -90, "dorsal"), (-90, -90, "palmar"), (0, -90, "radial side"), (-35, -125, "three-quarter"))
    written = []
    for name, pose in (("rest", np.zeros(45)), ("pregrasp", pregrasp_pose(asset)), ("fist", fist_pose(asset))):
        out = layer(hand_pose=torch.as_tensor(pose)[None])
        written.append(
            render_mesh(
                out_dir / f"hand_{asset.name}_{name}.png",
                out.vertices[0].numpy(),
                asset.faces,
                colors,
                views,
                title=f"{asset.name} hand ({asset.hash}), {name}: tips in full colour, finger regions pale",
            )
        )
    return written


def cmd_render(args: argparse.Namespace) -> int:
    asset, regions = _load(args)
    for p in render_hand_pictures(asset, regions, Path(args.out)):
        print(p)
    return 0
