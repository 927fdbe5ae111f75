"""Offline (scratch, run at commit fc046a7): how much of the true object the occupied slab covers,
and how much of it is not object, on the first N validation views (seed 0), for depth-image cell
widths and rim bands. python slab_coverage.py N"""

import sys

import numpy as np
import torch

import model.dcog.occlusion as occ
from model.benchmark import BenchmarkCase, BenchmarkConfig, case_view
from model.benchmark_cases import load_case_list
from model.dcog.occlusion import OcclusionGrid
from model.hand.asset import load_hand_asset
from model.pipeline import GraspPipeline

cases = [BenchmarkCase(o, s) for o, s in load_case_list("bench/results/validation_all/cases.json")][: int(sys.argv[1])]
view = sys.argv[2] if len(sys.argv) > 2 else "partial camera"
cfg = BenchmarkConfig(seed=0, variants=("partial view + camera",))
pipe = GraspPipeline.from_weights(load_hand_asset())
settings = [(None, 0.0), (1.5, 0.0), (2.0, 0.0), (3.0, 0.0), (2.0, 0.001), (2.0, 0.002), (3.0, 0.002)]
rows = []
for case in cases:
    mesh, pts, scene, facts = case_view(case, cfg, view)
    cloud, sc = scene.completed(pts, 1.0, pipe.completion)
    rng = np.random.default_rng(0)
    lo, hi = mesh.bounds
    s = rng.uniform(lo - 0.01, hi + 0.01, size=(40000, 3))
    inside = mesh.contains(s)
    out = {}
    for k, band in settings:
        occ.DEPTH_CELL_SPACINGS = k
        g = OcclusionGrid.build(sc.seen, sc.camera, torch.float64, "cpu", sc.back, 0.0, band)
        q = (torch.as_tensor(s) - g.camera) @ g.rotation.T
        z = q[:, 2]
        ab = q[:, :2] / z[:, None]
        ij = torch.floor((ab - g.origin) / g.cell).long()
        H, W = g.depth.shape
        ok = (ij[:, 0] >= 0) & (ij[:, 0] < H) & (ij[:, 1] >= 0) & (ij[:, 1] < W)
        ij = torch.where(ok[:, None], ij, torch.zeros_like(ij))
        d = g.depth[ij[:, 0], ij[:, 1]]
        b = g.back[ij[:, 0], ij[:, 1]]
        o = (ok & torch.isfinite(d) & (z >= d + occ.SURFACE_TOLERANCE_M) & (z <= b - occ.SURFACE_TOLERANCE_M)).numpy()
        out[(k, band)] = (float((o & inside).sum() / inside.sum()), float((o & ~inside).sum() / max(o.sum(), 1)))
    rows.append(out)
    print(case.object_id, {k: tuple(round(x, 2) for x in v) for k, v in out.items()}, flush=True)
for key in settings:
    a = np.array([r[key] for r in rows])
    print(
        key,
        "true covered (median, mean)",
        np.median(a[:, 0]).round(3),
        a[:, 0].mean().round(3),
        "not object",
        np.median(a[:, 1]).round(3),
    )
