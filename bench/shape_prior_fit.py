"""How often a fitted sphere, cylinder or box explains a camera view, and how
well its back beats the learned guess's, on objects the benchmark never uses: every primitive and
named object outside the test split, and every ``--blob-every``-th random blob, each seen once
clean and once with the benchmark's sensor noise and strays (strays removed as the pipeline removes
them). These views set the fit's thresholds (:mod:`model.geometry.primitive_fit`); the test split
plays no part.

    python bench/shape_prior_fit.py --out DIR [--blob-every 8] [--workers 2]

For each view: which shape was kept (or none), the median |guessed exit - the mesh's| along 300
rays for the fitted shape and for the shipped learned completion (mm), per group (primitive kind,
named objects, blobs; clean or noisy). Writes ``views.jsonl`` and ``summary.json``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

RAYS = 300
_LEARNED = {}


def _seed(object_id: str, noisy: bool) -> int:
    return int.from_bytes(hashlib.sha256(f"shape-prior:{object_id}:{int(noisy)}".encode()).digest()[:4], "little")


def group(object_id: str) -> str:
    if object_id.startswith("prim/"):
        return object_id.split("/")[1].split("_")[0]
    return "blob" if object_id.startswith("pb/random") else "named"


def one_view(job: tuple[str, bool, bool]) -> dict:
    import torch

    torch.set_num_threads(1)
    from model.completion.shape_prior import ShapePriorCompletion
    from model.completion.weights import LearnedCompletion
    from model.data.engine import posed_object
    from model.dcog.occlusion import camera_frame
    from model.geometry.outliers import outlier_mask
    from model.objects.views import SENSOR_NOISE_M, SENSOR_STRAY_FRACTION, camera_view, exit_distances
    from model.weights import shipped_weights

    object_id, noisy = job
    seed = _seed(object_id, noisy)
    mesh, _, _, _ = posed_object(object_id, seed, 3000)
    v = camera_view(
        mesh,
        3000,
        seed,
        noise_m=SENSOR_NOISE_M if noisy else (0.0, 0.0),
        outlier_fraction=SENSOR_STRAY_FRACTION if noisy else 0.0,
    )
    p = v.points[~outlier_mask(v.points)]
    _, q = camera_frame(p, v.camera)
    if "net" not in _LEARNED:
        _LEARNED["net"] = LearnedCompletion.load(shipped_weights("completion"))
    learned = _LEARNED["net"]
    prior = ShapePriorCompletion(learned)
    fit = prior.fit(q)
    pick = np.random.default_rng(0).choice(len(p), RAYS, replace=False)
    truth = exit_distances(mesh, v.camera, p[pick])
    ok = np.isfinite(truth)

    def err(depth):
        return float(np.median(np.abs(depth[pick] - truth)[ok])) * 1000

    return {
        "object_id": object_id,
        "group": group(object_id),
        "noisy": noisy,
        "kind": None if fit.shape is None else fit.shape.kind,
        "residual_mm": fit.residual_m * 1000,
        "allowance_mm": fit.allowance_m * 1000,
        "rough_mm": fit.rough_m * 1000,
        "tried_mm": {k: [a * 1000, b * 1000] for k, (a, b) in fit.tried.items()},
        "learned_mm": err(learned.back_depths(q)),
        "prior_mm": err(prior.back_depths(q)),
    }


def main() -> None:
    from tqdm import tqdm

    from model.objects.split import object_ids

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--blob-every", type=int, default=8)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    ids = object_ids("train")
    shapes = [i for i in ids if not i.startswith("pb/random")]
    blobs = [i for i in ids if i.startswith("pb/random")][:: args.blob_every]
    jobs = [(i, noisy) for i in shapes + blobs for noisy in (False, True)]
    args.out.mkdir(parents=True, exist_ok=True)
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(tqdm(pool.map(one_view, jobs), total=len(jobs), desc="views", unit="view"))
    (args.out / "views.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    summary = {}
    for g in sorted({r["group"] for r in rows}):
        for noisy in (False, True):
            sel = [r for r in rows if r["group"] == g and r["noisy"] == noisy]
            fitted = [r for r in sel if r["kind"] is not None]
            summary[f"{g}{' noisy' if noisy else ''}"] = {
                "views": len(sel),
                "fitted": len(fitted),
                "kinds": {k: sum(r["kind"] == k for r in fitted) for k in sorted({r["kind"] for r in fitted})},
                "fitted_better": sum(r["prior_mm"] < r["learned_mm"] for r in fitted),
                "fitted_worse_by_2mm": sum(r["prior_mm"] > r["learned_mm"] + 2 for r in fitted),
                "learned_mm_median": float(np.median([r["learned_mm"] for r in sel])),
                "guess_mm_median": float(np.median([r["prior_mm"] for r in sel])),
                "fitted_learned_mm_median": float(np.median([r["learned_mm"] for r in fitted])) if fitted else None,
                "fitted_prior_mm_median": float(np.median([r["prior_mm"] for r in fitted])) if fitted else None,
            }
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1))
    print(f"{'group':16s} {'views':>5s} {'fitted':>6s} {'better':>6s} {'worse2':>6s} {'learned':>8s} {'guess':>8s}")
    for g, s in summary.items():
        print(
            f"{g:16s} {s['views']:5d} {s['fitted']:6d} {s['fitted_better']:6d} {s['fitted_worse_by_2mm']:6d} "
            f"{s['learned_mm_median']:8.2f} {s['guess_mm_median']:8.2f}"
        )


if __name__ == "__main__":
    main()
