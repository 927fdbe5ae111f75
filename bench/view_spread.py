"""Whether the learned back knows where it is unsure: on every case of a committed list seen by
the benchmark's camera ("partial view + camera", benchmark seed 0), each ray's spread over
SPREAD_READS turned reads of the view (:meth:`model.completion.weights.LearnedCompletion.back_spread`)
against its error (the shipped guess minus where the ray leaves the whole mesh).

    python bench/view_spread.py --cases bench/results/validation_all/cases.json [--completion W]

Prints the rank correlations, per ray and per view, and the error in three bands of spread. About
5 min for 78 cases.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def main() -> None:
    from scipy.stats import spearmanr
    from tqdm import tqdm

    from model.benchmark import BenchmarkCase, BenchmarkConfig, case_view
    from model.benchmark_cases import CASES_PATH, load_case_list
    from model.completion.weights import LearnedCompletion
    from model.dcog.occlusion import camera_frame
    from model.objects.views import exit_distances
    from model.weights import resolve_weights

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", default=str(CASES_PATH))
    ap.add_argument("--completion", default="shipped")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    guess = LearnedCompletion.load(resolve_weights(args.completion, "completion"))
    cfg = BenchmarkConfig(variants=("partial view + camera",), seed=args.seed)
    errors, spreads, views = [], [], []
    for oid, s in tqdm(load_case_list(args.cases), unit="view"):
        mesh, pts, scene, _ = case_view(BenchmarkCase(oid, s), cfg, "partial camera")
        _, q = camera_frame(pts, scene.camera)
        truth = exit_distances(mesh, scene.camera, pts)
        ok = np.isfinite(truth)
        e = (guess.back_depths(q) - truth)[ok]
        sp = guess.back_spread(q)[ok]
        errors.append(e)
        spreads.append(sp)
        views.append((np.median(np.abs(e)), np.median(sp)))
    e, sp, v = np.concatenate(errors), np.concatenate(spreads), np.asarray(views)
    print(
        f"{len(v)} views, {len(e)} rays: median |error| {1000 * np.median(np.abs(e)):.2f} mm, median spread "
        f"{1000 * np.median(sp):.2f} mm"
    )
    print(
        f"rank correlation of spread with |error|: per ray {spearmanr(np.abs(e), sp)[0]:+.2f}, per view "
        f"(medians) {spearmanr(v[:, 0], v[:, 1])[0]:+.2f}; with how far a ray is too shallow "
        f"{spearmanr(np.maximum(0, -e), sp)[0]:+.2f}"
    )
    lo, hi = np.quantile(sp, [0.5, 0.8])
    for name, m in (("lower half", sp < lo), ("50-80 %", (sp >= lo) & (sp < hi)), ("top fifth", sp >= hi)):
        print(
            f"  spread {name:10s}: median |error| {1000 * np.median(np.abs(e[m])):.2f} mm, more than 5 mm too "
            f"shallow {100 * np.mean(e[m] < -0.005):.1f} %"
        )


if __name__ == "__main__":
    main()
