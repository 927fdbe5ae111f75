"""The hand-collision term computed two ways: autograd through ``capsule_overlap`` against
``capsule_energy``'s one node with a hand-written gradient (same values and gradients, tested).

DCoG runs (geometric maps, 6 × 300, 3,000 points, no classifier) on four primitive shapes, each
way once per repeat, the order swapped every repeat (A B, B A), one torch thread. Prints the
median ``optimize_s`` of each and the median of per-pair ratios, and writes them as JSON.

    python bench/collision_impl_cost.py --repeats 2 --out bench/results/natural_pick_v1/collision_impl_cost.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()

    import torch
    import trimesh

    import model.dcog.optimizer as optimizer
    from model.dcog.config import DCoGConfig
    from model.hand.asset import load_hand_asset
    from model.hand.collision import capsule_energy, capsule_overlap, end_points
    from model.pipeline import GraspPipeline

    torch.set_num_threads(1)

    def plain(v, ids, w, radii, pairs):
        return (capsule_overlap(end_points(v, ids, w), radii, pairs) ** 2).sum(1)

    pipe = GraspPipeline(load_hand_asset("builtin"), None, None)
    shapes = {
        "cylinder r3.5 h12": trimesh.creation.cylinder(0.035, 0.12),
        "box 6x5x10": trimesh.creation.box((0.06, 0.05, 0.1)),
        "ball r4": trimesh.creation.icosphere(2, 0.04),
        "box 20x15x5": trimesh.creation.box((0.2, 0.15, 0.05)),
    }
    times: dict[str, list[float]] = {"autograd": [], "fused": []}
    ways = {"autograd": plain, "fused": capsule_energy}
    for rep in range(args.repeats):
        for k, mesh in enumerate(shapes.values()):
            pts = np.asarray(trimesh.sample.sample_surface(mesh, 3000, seed=k)[0])
            order = ("autograd", "fused") if rep % 2 == 0 else ("fused", "autograd")
            for name in order:
                optimizer.capsule_energy = ways[name]
                run = pipe.run(pts, config=DCoGConfig(seed=k), source="geometric", answer="dcog")
                times[name].append(run.timings["optimize_s"])
    optimizer.capsule_energy = capsule_energy
    a, f = np.array(times["autograd"]), np.array(times["fused"])
    out = {
        "shapes": list(shapes),
        "repeats": args.repeats,
        "median_optimize_s": {"autograd": float(np.median(a)), "fused": float(np.median(f))},
        "median_ratio_autograd_over_fused": float(np.median(a / f)),
        "optimize_s": times,
    }
    print(json.dumps({k: v for k, v in out.items() if k != "optimize_s"}, indent=1))
    if args.out:
        Path(args.out).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
