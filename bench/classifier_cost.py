"""E_net's cost inside DCoG: milliseconds per iteration of the classifier's forward and backward
for the 6 hands of one run, by network width and point counts, next to a DCoG iteration without
it measured in the same process. Chooses the classifier's size and ``net_every``.

python bench/classifier_cost.py [--threads 2] [--out bench/results/classifier_cost.json]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch
import trimesh

from model.classifier.inputs import hand_point_ids, object_point_ids
from model.classifier.network import ClassifierConfig, GraspClassifier, net_energy
from model.contact.proposer import propose_contacts
from model.dcog.config import DCoGConfig
from model.dcog.generate import generate_grasp
from model.hand.asset import load_hand_asset
from model.hand.layer import HandLayer
from model.hand.regions import hand_regions


def _median_ms(fn, reps: int) -> float:
    fn()
    ts = []
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts) * 1e3)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--reps", type=int, default=15)
    ap.add_argument("--out", default="bench/results/classifier_cost.json")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    asset = load_hand_asset("builtin")
    layer, regions = HandLayer(asset), hand_regions(asset)
    pts, _ = trimesh.sample.sample_surface(trimesh.creation.box((0.06, 0.05, 0.12)), 3000, seed=0)
    pts = np.asarray(pts)
    lab = propose_contacts(pts - pts.mean(0), seed=0)
    cfg = DCoGConfig(iterations=40, directions=6)
    dcog_ms = []
    for _ in range(3):
        r = generate_grasp(layer, regions, pts, lab, config=cfg)
        dcog_ms.append(r.timings["optimize_s"] / cfg.iterations * 1e3)
    base = float(np.median(dcog_ms))
    print(f"DCoG iteration without E_net (6 hands): median {base:.1f} ms")
    rows = []
    v0 = layer(hand_pose=torch.zeros(6, 45), return_normals=False).vertices.detach()
    obj = torch.from_numpy(pts - pts.mean(0)).float()
    for width in (16, 32, 64):
        net_cfg = ClassifierConfig(point_dims=(width, 2 * width, 4 * width), head_dims=(2 * width, width))
        model = GraspClassifier(net_cfg)
        params = sum(p.numel() for p in model.parameters())
        for hp, op in ((128, 256), (256, 512), (512, 1024)):
            energy = net_energy(
                model,
                torch.as_tensor(hand_point_ids(asset.v_template, hp)),
                torch.as_tensor(object_point_ids(len(obj), op)),
            )

            def step(energy=energy):
                v = v0.clone().requires_grad_(True)
                energy(v[:, energy.hand_ids], obj).sum().backward()

            ms = _median_ms(step, args.reps)
            row = {
                "width": width,
                "params": params,
                "hand_points": hp,
                "object_points": op,
                "ms_per_call": ms,
                "fraction_of_dcog_iteration": ms / base,
            }
            rows.append(row)
            print(
                f"width {width:3d} ({params:7d} params) H={hp:4d} O={op:4d}: {ms:6.2f} ms = {ms / base:5.1%} "
                f"of an iteration; every 5th: {ms / base / 5:5.1%}"
            )
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps({"threads": args.threads, "dcog_iteration_ms": base, "rows": rows}, indent=1))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
