"""Whether the benchmark's random camera is independent of the random pose of the object it views.

A case's object is scaled and posed from the case's seed (:func:`model.data.engine.posed_object`),
and its camera is drawn by :func:`model.benchmark.case_view` from a seed made of the benchmark's
seed and the case's. If the two draws share a random stream, the camera's direction in the
object's own frame is not uniform, and the views of that benchmark seed are not a fair sample. A
flat box (10 x 6 x 2 cm) is posed and viewed as the benchmark would for ``--draws`` case seeds;
for a uniform direction each |component| has mean 0.5 (standard error 0.289 / sqrt(draws)).

    python bench/view_seed_independence.py --seeds 0 1 2 --draws 2000 [--formula case-offset]

``--formula case-offset`` checks the seeding the benchmark used before it had a stream of its own
for views, ``(seed * 7919 + case seed) % 2**31``, under which seed 0 reuses the pose's stream.
"""

from __future__ import annotations

import argparse

import numpy as np
import trimesh


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="benchmark seeds")
    ap.add_argument("--draws", type=int, default=2000, help="case seeds per benchmark seed")
    ap.add_argument("--formula", choices=["current", "case-offset"], default="current")
    args = ap.parse_args()
    from model.benchmark import BenchmarkConfig, view_seed
    from model.objects import random_pose, random_scale
    from model.objects.views import random_camera

    box = trimesh.creation.box((0.10, 0.06, 0.02))
    se = 0.289 / np.sqrt(args.draws)
    print(f"mean |component| of the camera's direction in the object's frame (uniform: 0.500 ± {se:.3f})")
    for b in args.seeds:
        cfg = BenchmarkConfig(seed=b)
        comps = []
        for case_seed in range(args.draws):
            rng = np.random.default_rng(case_seed)  # as posed_object draws it
            random_scale(rng)
            pose = random_pose(rng)
            mesh = box.copy()
            mesh.apply_transform(np.vstack([np.c_[pose.rotation, pose.translation], [0, 0, 0, 1]]))
            if args.formula == "current":
                seed = view_seed(cfg, case_seed)
            else:
                seed = (b * 7919 + case_seed) % 2**31
            cam = random_camera(mesh, np.random.default_rng(seed))
            d = cam - mesh.bounds.mean(0)
            comps.append(np.abs(pose.rotation.T @ (d / np.linalg.norm(d))))
        m = np.mean(comps, axis=0)
        worst = float(np.max(np.abs(m - 0.5)) / se)
        print(f"seed {b}: x {m[0]:.3f}  y {m[1]:.3f}  z {m[2]:.3f}  (largest departure {worst:.1f} standard errors)")


if __name__ == "__main__":
    main()
