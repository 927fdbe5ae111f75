"""Diversity of GrainGrasp's grasps: several z for one object give different maps and grasps.

Per case, S maps are sampled from the CVAE (z ~ N(0, I)) and DCoG grasps each. Reported: the map
label disagreement and the fingertip spread (mean pairwise distance of the same fingertip, cm)
between the S grasps; as a control, the spread of S grasps from one map with S DCoG seeds (Drop's
randomness alone). Also a picture of one case's maps and grasps.

python bench/diversity.py --heldout DIR [--cases 10] [--samples 4] [--out bench/results/diversity]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from model.benchmark import BenchmarkCase, BenchmarkConfig, benchmark_objects, case_object, cases_from_heldout
from model.classifier.train import load_weights as load_classifier
from model.cvae.train import load_weights as load_cvae
from model.dcog.config import DCoGConfig
from model.evaluation.diversity import map_disagreement, tip_spread
from model.hand.asset import FINGERS, load_hand_asset
from model.hand.render import FINGER_COLORS, SKIN, render_mesh
from model.objects import object_ids
from model.pipeline import GraspPipeline, weights_for_map
from model.weights import shipped_weights


def _grasp_tips(pipe: GraspPipeline, pts: np.ndarray, labels: np.ndarray, cfg: DCoGConfig):
    fw, _ = weights_for_map(labels, cfg.finger_weights)
    if sum(fw) == 0:
        return None, None
    res = pipe.grasp(pts, config=cfg.with_(finger_weights=fw), contact_map=labels)
    v = res.best.vertices
    return v[pipe.asset.tip_vertex_ids], v


def _map_figure(path: Path, pts: np.ndarray, maps: np.ndarray, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors = np.array([(0.8, 0.8, 0.8), *[FINGER_COLORS[f] for f in FINGERS]])
    fig = plt.figure(figsize=(4 * len(maps), 4))
    for i, lab in enumerate(maps):
        ax = fig.add_subplot(1, len(maps), i + 1, projection="3d")
        order = np.argsort(lab > 0)  # contacts drawn last, on top
        ax.scatter(*pts[order].T, c=colors[lab[order]], s=np.where(lab[order] > 0, 6, 1))
        ax.set_box_aspect(np.ptp(pts, axis=0))
        ax.set_axis_off()
        ax.set_title(f"z sample {i + 1}")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--heldout", default=None, help="a test-split data run (default: catalogue objects)")
    ap.add_argument("--cases", type=int, default=10)
    ap.add_argument("--samples", type=int, default=4)
    ap.add_argument("--iterations", type=int, default=300)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--out", default="bench/results/diversity")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    asset = load_hand_asset("builtin")
    pipe = GraspPipeline(asset, load_cvae(shipped_weights("cvae")), load_classifier(shipped_weights("classifier")))
    if args.heldout:
        cases = cases_from_heldout(args.heldout, args.cases)
    else:
        cases = [BenchmarkCase(o) for o in benchmark_objects(object_ids("test"), args.cases)]
    bcfg = BenchmarkConfig(cvae_weights=None, classifier_weights=None, variants=("geometric maps",))
    dcfg = DCoGConfig(iterations=args.iterations)
    rows = []
    for ci, case in enumerate(tqdm(cases, desc="cases", unit="case")):
        mesh, pts = case_object(case, bcfg)
        maps = pipe.contact_maps(pts, n_samples=args.samples, seed=0).labels
        z_tips, z_hands = [], []
        for s in range(args.samples):
            t, v = _grasp_tips(pipe, pts, maps[s], dcfg.with_(seed=0))
            if t is not None:
                z_tips.append(t)
                z_hands.append(v)
        seed_tips = []
        for s in range(args.samples):
            t, _ = _grasp_tips(pipe, pts, maps[0], dcfg.with_(seed=s))
            if t is not None:
                seed_tips.append(t)
        row = {
            "case": case.key,
            "map_disagreement": map_disagreement(maps),
            "tip_spread_cm_over_z": tip_spread(np.stack(z_tips)) * 100 if len(z_tips) > 1 else None,
            "tip_spread_cm_over_dcog_seed": tip_spread(np.stack(seed_tips)) * 100 if len(seed_tips) > 1 else None,
            "usable_maps": len(z_tips),
        }
        rows.append(row)
        if ci == 0:
            _map_figure(out / "maps.png", pts, maps, f"{case.key}: {args.samples} contact maps from one cloud")
            for s, v in enumerate(z_hands):
                V = np.concatenate([v, mesh.vertices])
                F = np.concatenate([asset.faces, mesh.faces + len(v)])
                col = np.concatenate([np.tile(SKIN, (len(v), 1)), np.tile([0.45, 0.6, 0.9], (len(mesh.vertices), 1))])
                render_mesh(out / f"grasp_z{s + 1}.png", V, F, col, views=((25, -60, "view 1"), (25, 120, "view 2")),
                            title=f"{case.key}: grasp from z sample {s + 1}")  # fmt: skip

    def med(key):
        vals = [r[key] for r in rows if r[key] is not None]
        return float(np.median(vals)) if vals else None

    summary = {
        "cases": len(rows),
        "samples": args.samples,
        "median_map_disagreement": med("map_disagreement"),
        "median_tip_spread_cm_over_z": med("tip_spread_cm_over_z"),
        "median_tip_spread_cm_over_dcog_seed": med("tip_spread_cm_over_dcog_seed"),
        "rows": rows,
    }
    (out / "diversity.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps({k: v for k, v in summary.items() if k != "rows"}, indent=1))


if __name__ == "__main__":
    main()
