"""DCoG speed on this machine: seconds per object and where an iteration's time goes.

    python bench/dcog_speed.py [--threads 2] [--repeats 3] [--out bench/results/dcog_speed.json]

Runs 6 directions x 300 iterations x 3,000 points on a box and a blob (median of --repeats runs,
after one warm-up), then times each stage of one iteration in isolation with the hand on the object.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch
import trimesh

from model.contact.proposer import propose_contacts
from model.dcog.config import DCoGConfig
from model.dcog.energies import finger_energy, penetration_energy, tip_energies
from model.dcog.optimizer import run_dcog
from model.dcog.proximity import ObjectIndex, neighbour_table, refine_nearest
from model.hand.asset import FINGERS, load_hand_asset
from model.hand.layer import HandLayer
from model.hand.regions import hand_regions


def _median_ms(f, n: int = 30) -> float:
    f()
    ts = []
    for _ in range(n):
        t = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts) * 1e3)


def stage_costs(layer: HandLayer, regions, pts: np.ndarray, lab: np.ndarray, B: int = 6) -> dict[str, float]:
    obj = ObjectIndex.build(pts, lab, torch.float32, torch.device("cpu"))
    pose = torch.zeros(B, 45, requires_grad=True)
    tips = [torch.as_tensor(regions.tips[f]) for f in FINGERS]
    fid = torch.as_tensor(np.concatenate([regions.fingers[f] for f in FINGERS]))
    fw = torch.ones(5)
    table = torch.as_tensor(neighbour_table(layer.asset.faces, layer.num_vertices))
    with torch.no_grad():
        v0 = layer(hand_pose=pose).vertices
        v0 = v0 - v0.mean(1, keepdim=True)  # the hand's centroid on the object's: the worst case
    pc = obj.penetration_candidates(v0)

    def fwd():
        out = layer(hand_pose=pose, normals="skinned")
        return out.vertices - out.vertices.detach().mean(1, keepdim=True), out.normals

    def full():
        v, n = fwd()
        t = tip_energies([v[:, i] for i in tips], [n[:, i] for i in tips], obj.contacts, fw, 0.2, None)
        fv = v[:, fid]
        d = finger_energy(fv, n[:, fid], obj.nearest_points(fv), 0.2, None)
        e, _ = penetration_energy(pc[0], v, n, pc[1], pc[2])
        (t.dis + t.dct + d + e).sum().backward()

    v, n = fwd()
    return {
        "hand layer forward (skinned normals)": _median_ms(fwd),
        "E_dis + E_dct": _median_ms(
            lambda: tip_energies([v[:, i] for i in tips], [n[:, i] for i in tips], obj.contacts, fw, 0.2, None)
        ),
        "E_dcf nearest (object KD-tree)": _median_ms(lambda: obj.nearest_points(v[:, fid])),
        "E_pen exact search (per-hand KD-trees)": _median_ms(lambda: obj.penetration_candidates(v0), 10),
        "E_pen mesh walk": _median_ms(lambda: refine_nearest(pc[0], v0, pc[1], table)),
        "forward + backward, no E_pen search": _median_ms(full),
        "E_pen candidates per hand (worst case)": float(pc[2].sum(1).float().mean()),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default="bench/results/dcog_speed.json")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    asset = load_hand_asset("builtin")
    layer, regions = HandLayer(asset), hand_regions(asset)
    objects = {
        "box 6x4.5x11 cm": trimesh.creation.box((0.06, 0.045, 0.11)),
        "capsule r2.5 h8 cm": trimesh.creation.capsule(height=0.08, radius=0.025),
    }
    report: dict = {"threads": args.threads, "hand_vertices": asset.num_vertices, "objects": {}}
    for name, mesh in objects.items():
        pts, _ = trimesh.sample.sample_surface(mesh, 3000, seed=0)
        pts = np.asarray(pts) - np.asarray(pts).mean(0)
        lab = propose_contacts(pts, seed=0)
        cfg = DCoGConfig(iterations=300, directions=6)
        run_dcog(layer, regions, pts, lab, cfg.with_(iterations=5))  # warm-up
        secs = [run_dcog(layer, regions, pts, lab, cfg).optimize_s for _ in range(args.repeats)]
        report["objects"][name] = {"seconds": secs, "median_s": float(np.median(secs))}
        print(f"{name}: median {np.median(secs):.2f} s per object ({np.median(secs) / 300 * 1e3:.1f} ms/iteration)")
        if "stages_ms" not in report:
            report["stages_ms"] = stage_costs(layer, regions, pts, lab)
    for k, v in report["stages_ms"].items():
        print(f"  {k:42s} {v:8.2f}")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
