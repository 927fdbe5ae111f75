"""Diversity of the grasps each way of making contact maps gives one object.

Per case, S maps are made and DCoG grasps each (DCoG seed s for map s), by three methods: the
CVAE (z ~ N(0, I), seeds 0..S-1), the geometric proposer's one rule (seeds 0..S-1), and the
proposer with a random :class:`~model.contact.proposer.GraspStyle` per map (the data engine's
training layouts). Reported per method: the map label disagreement and the fingertip spread (mean
pairwise distance of the same fingertip, cm) between the S grasps of a case, medians over cases;
and GraspTTA's measure over every grasp of every case (k-means with 20 clusters over the 21 joint
positions, centred at the cloud's centroid, whitened: the histogram's entropy and the mean
distance to the cluster centre). As a control, the spread of S grasps from one CVAE map with S
DCoG seeds (Drop's randomness alone). Also a picture of one case's CVAE maps and grasps.

The benchmark's other rows can be asked for by name (``--methods``), each making a case's S
grasps the way that row makes its one: "cvae with E_net" (the paper's λ_net), "cvae best-of-4"
(grasp s is the hold head's pick of four draws, seeds 4s..4s+3) and "only opt." (the map
annotated from the geometric proposer's grasp with seed s).

The cases are the first ``--cases`` of the committed benchmark list (model/benchmark_cases.json),
so no method's success chose them.

python bench/diversity.py [--cases 16] [--samples 4] [--temperature 1.0] [--methods cvae,geometric] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
from case_runs import add_case_options, pipeline_and_cases
from tqdm import tqdm

from model.benchmark import BenchmarkConfig, case_object
from model.contact.annotate import annotate_contacts
from model.contact.proposer import propose_contacts, random_style
from model.contact.render import render_contact_maps
from model.data.engine import ANNOTATION_MAX_DISTANCE_M
from model.dcog.config import PAPER_NET_WEIGHT, DCoGConfig
from model.dcog.generate import DCoGRun
from model.evaluation.diversity import cluster_diversity, map_disagreement, tip_spread
from model.hand.render import SKIN, render_mesh
from model.pipeline import GraspPipeline, weights_for_map


def _result(pipe: GraspPipeline, pts: np.ndarray, labels: np.ndarray, cfg: DCoGConfig) -> DCoGRun | None:
    fw, _ = weights_for_map(labels, cfg.finger_weights)
    if sum(fw) == 0:
        return None
    return pipe.run(pts, config=cfg.with_(finger_weights=fw), contact_map=labels)


def _grasp(pipe: GraspPipeline, pts: np.ndarray, labels: np.ndarray, cfg: DCoGConfig):
    """-> (tips (5, 3), keypoints (21, 3) centred at the cloud's centroid, vertices) or Nones."""
    return _describe(pipe, pts, _result(pipe, pts, labels, cfg))


def _describe(pipe: GraspPipeline, pts: np.ndarray, res: DCoGRun | None):
    if res is None:
        return None, None, None
    v = res.best.vertices
    return v[pipe.asset.tip_vertex_ids], pipe.joints(res.best.mano) - pts.mean(0), v


METHODS = ("cvae", "geometric", "geometric varied")
ROW_METHODS = ("cvae with E_net", "cvae best-of-4", "only opt.")


def _row_grasps(pipe: GraspPipeline, pts: np.ndarray, method: str, samples: int, cfg: DCoGConfig):
    """-> (maps (S, N) used, S grasps as :func:`_describe` gives them) for one of ROW_METHODS."""
    cvae_maps = pipe.contact_maps(pts, n_samples=samples, seed=0).labels
    maps, results = [], []
    for s in range(samples):
        if method == "cvae with E_net":
            labels = cvae_maps[s]
            res = _result(pipe, pts, labels, cfg.with_(seed=s, weights=replace(cfg.weights, net=PAPER_NET_WEIGHT)))
        elif method == "cvae best-of-4":
            draws = pipe.contact_maps(pts, n_samples=4, seed=4 * s).labels
            runs = [(d, _result(pipe, pts, d, cfg.with_(seed=4 * s + j))) for j, d in enumerate(draws)]
            runs = [(d, r) for d, r in runs if r is not None]
            labels, res = runs[pipe.pool([r for _, r in runs], pts, seed=4 * s).best.sample]
        else:
            geo = _result(pipe, pts, propose_contacts(pts - pts.mean(0), seed=s), cfg.with_(seed=s))
            tips = pipe.regions.tips
            labels = annotate_contacts(pts, geo.best.vertices, tips, max_distance=ANNOTATION_MAX_DISTANCE_M)
            res = _result(pipe, pts, labels, cfg.with_(seed=s))
        maps.append(labels)
        results.append(_describe(pipe, pts, res))
    return np.stack(maps), results


def _maps(pipe: GraspPipeline, pts: np.ndarray, method: str, samples: int, temperature: float = 1.0) -> np.ndarray:
    if method == "cvae":
        return pipe.contact_maps(pts, n_samples=samples, seed=0, temperature=temperature).labels
    rng = np.random.default_rng(0)
    styles = [random_style(rng) if method == "geometric varied" else None for _ in range(samples)]
    return np.stack([propose_contacts(pts - pts.mean(0), seed=s, style=st) for s, st in enumerate(styles)])


def main() -> None:
    ap = argparse.ArgumentParser()
    add_case_options(ap, cases=16, out="bench/results/diversity")
    ap.add_argument("--temperature", type=float, default=1.0, help="the CVAE's z ~ N(0, t² I)")
    ap.add_argument("--methods", default=",".join(METHODS), help=f"comma-separated, of {METHODS + ROW_METHODS}")
    args = ap.parse_args()
    methods = tuple(m for m in args.methods.split(",") if m)
    if unknown := [m for m in methods if m not in METHODS + ROW_METHODS]:
        raise SystemExit(f"unknown methods {unknown}; choose from {METHODS + ROW_METHODS}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    pipe, cases = pipeline_and_cases(args)
    asset = pipe.asset
    bcfg = BenchmarkConfig(cvae_weights=None, classifier_weights=None, variants=("geometric maps",))
    dcfg = DCoGConfig(iterations=args.iterations)
    rows, keypoints = [], {m: [] for m in methods}
    for ci, case in enumerate(tqdm(cases, desc="cases", unit="case")):
        mesh, pts = case_object(case, bcfg)
        row = {"case": case.key}
        for method in methods:
            if method in ROW_METHODS:
                maps, grasps = _row_grasps(pipe, pts, method, args.samples, dcfg)
            else:
                maps = _maps(pipe, pts, method, args.samples, args.temperature)
                grasps = [_grasp(pipe, pts, maps[s], dcfg.with_(seed=s)) for s in range(args.samples)]
            tips = [g[0] for g in grasps if g[0] is not None]
            keypoints[method] += [g[1] for g in grasps if g[1] is not None]
            row[method] = {
                "map_disagreement": map_disagreement(maps),
                "tip_spread_cm": tip_spread(np.stack(tips)) * 100 if len(tips) > 1 else None,
            }
            if method == "cvae" and ci == 0:
                render_contact_maps(
                    out / "maps.png", [(pts, maps, f"{case.key}: {args.samples} CVAE maps of one cloud")]
                )
                for s, (_, _, v) in enumerate(grasps):
                    if v is None:
                        continue
                    V = np.concatenate([v, mesh.vertices])
                    F = np.concatenate([asset.faces, mesh.faces + len(v)])
                    col = np.concatenate(
                        [np.tile(SKIN, (len(v), 1)), np.tile([0.45, 0.6, 0.9], (len(mesh.vertices), 1))]
                    )
                    views = ((25, -60, "view 1"), (25, 120, "view 2"))
                    render_mesh(
                        out / f"grasp_z{s + 1}.png",
                        V,
                        F,
                        col,
                        views=views,
                        title=f"{case.key}: grasp from z sample {s + 1}",
                    )
        maps = _maps(pipe, pts, "cvae", 1, args.temperature)
        seed_tips = [
            t
            for t, _, _ in (_grasp(pipe, pts, maps[0], dcfg.with_(seed=s)) for s in range(args.samples))
            if t is not None
        ]
        row["tip_spread_cm_over_dcog_seed"] = tip_spread(np.stack(seed_tips)) * 100 if len(seed_tips) > 1 else None
        rows.append(row)

    def med(vals):
        vals = [v for v in vals if v is not None]
        return float(np.median(vals)) if vals else None

    summary = {"cases": len(rows), "samples": args.samples, "temperature": args.temperature, "methods": {}}
    for method in methods:
        entropy, size = cluster_diversity(np.stack(keypoints[method]), k=min(20, len(keypoints[method])))
        summary["methods"][method] = {
            "median_map_disagreement": med(r[method]["map_disagreement"] for r in rows),
            "median_tip_spread_cm": med(r[method]["tip_spread_cm"] for r in rows),
            "cluster_entropy": entropy,
            "cluster_size": size,
            "grasps": len(keypoints[method]),
        }
    summary["median_tip_spread_cm_over_dcog_seed"] = med(r["tip_spread_cm_over_dcog_seed"] for r in rows)
    summary["rows"] = rows
    (out / "diversity.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps({k: v for k, v in summary.items() if k != "rows"}, indent=1))


if __name__ == "__main__":
    main()
