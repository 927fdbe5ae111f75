"""How well one camera view's unseen back is guessed: along each seen point's ray, the guessed
exit depth (:func:`model.dcog.occlusion.ray_completion`) minus where the ray really leaves the
mesh, over a committed case list's views (the benchmark's own cameras, no noise).

    python bench/view_completion.py --cases bench/results/validation_all/cases.json --out DIR \
        [--completion model/weights/completion.pt]

With ``--completion``, the learned guess (:class:`model.completion.weights.LearnedCompletion`) is
measured beside the rim sphere's, on the same rays, with their paired difference per view. With
``--shape-prior`` too, the guess of :mod:`model.completion.shape_prior` (a fitted sphere,
cylinder or box where one explains the view, the learned guess elsewhere) is measured as
``prior_``, and each view says which shape, if any, was fitted.

The errors are also given by where the ray lies in its view: the third of the view's points
nearest the seen outline ("rim"), the middle third and the innermost ("centre")
(:func:`model.completion.features.radial_bands`).

Positive errors are a back guessed too deep (fingers put on it float), negative ones too shallow
(fingers on it sink into the object). 300 rays per view, seeded; a ray that misses the mesh
(a seen point on a sliver) is left out. Prints the figures and writes ``completion.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

RAYS = 300


def main() -> None:
    from tqdm import tqdm

    from model.benchmark import BenchmarkCase, BenchmarkConfig, case_view
    from model.benchmark_cases import CASES_PATH, load_case_list
    from model.completion.features import BANDS, radial_bands
    from model.dcog.occlusion import camera_frame, ray_completion
    from model.objects.views import exit_distances

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", default=str(CASES_PATH))
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--completion", default=None, help="weights of a learned completion to measure beside it")
    ap.add_argument("--seed", type=int, default=0, help="the benchmark seed whose views are measured")
    ap.add_argument("--turns", type=int, default=1, help="turned copies the learned guess averages")
    ap.add_argument(
        "--shape-prior",
        action="store_true",
        help="also measure a fitted sphere, cylinder or box where one explains the view, the learned guess elsewhere",
    )
    args = ap.parse_args()
    learned = None
    if args.completion:
        from model.completion.weights import LearnedCompletion

        learned = LearnedCompletion.load(args.completion, turns=args.turns)
    prior = None
    if args.shape_prior:
        from model.completion.shape_prior import ShapePriorCompletion

        prior = ShapePriorCompletion(learned)
    cfg = BenchmarkConfig(seed=args.seed)
    per_case, errors, learned_errors, prior_errors, bands = [], [], [], [], []
    for object_id, seed in tqdm(load_case_list(args.cases), desc="views", unit="case"):
        mesh, points, scene, _ = case_view(BenchmarkCase(object_id, seed), cfg, "partial camera")
        camera = scene.camera
        pick = np.random.default_rng(0).choice(len(points), RAYS, replace=False)
        far = exit_distances(mesh, camera, points[pick])
        known = np.isfinite(far)
        bands.append(radial_bands(camera_frame(points, camera)[1])[pick][known])
        row = {"object_id": object_id, "seed": seed}
        guesses = (("", None, errors), ("learned_", learned, learned_errors), ("prior_", prior, prior_errors))
        for name, guess, out in guesses:
            if name and guess is None:
                continue
            back = ray_completion(points, camera, guess=guess)[pick]
            e = (np.linalg.norm(back - camera, axis=1) - far)[known] * 1000
            out.append(e)
            row.update({f"{name}median_mm": float(np.median(e)), f"{name}abs_median_mm": float(np.median(np.abs(e)))})
        if prior is not None:
            shape = prior.fit(camera_frame(points, camera)[1]).shape
            row["prior_shape"] = None if shape is None else shape.kind
        per_case.append(row)
    summary = {"cases": len(per_case)}
    band = np.concatenate(bands)  # 0 rim, 1 middle, 2 centre
    for name, errs in (("", errors), ("learned_", learned_errors), ("prior_", prior_errors)):
        if not errs:
            continue
        e = np.concatenate(errs)
        for b, where in enumerate(BANDS):
            eb = e[band == b]
            summary[f"{name}{where}_median_mm"] = float(np.median(eb))
            summary[f"{name}{where}_abs_median_mm"] = float(np.median(np.abs(eb)))
            summary[f"{name}{where}_shallow_over_5mm"] = float((eb < -5).mean())
        summary.update(
            {
                f"{name}rays": int(len(e)),
                f"{name}median_mm": float(np.median(e)),
                f"{name}abs_median_mm": float(np.median(np.abs(e))),
                f"{name}mean_abs_mm": float(np.mean(np.abs(e))),
                f"{name}p10_mm": float(np.percentile(e, 10)),
                f"{name}p90_mm": float(np.percentile(e, 90)),
                f"{name}within_5mm": float((np.abs(e) < 5).mean()),
                f"{name}shallow_over_5mm": float((e < -5).mean()),
                f"{name}case_abs_median_mm_median": float(np.median([c[f"{name}abs_median_mm"] for c in per_case])),
            }
        )
    if learned_errors:
        better = [c["learned_abs_median_mm"] < c["abs_median_mm"] for c in per_case]
        summary["views_learned_better"] = int(sum(better))
    if prior_errors:
        fitted = [c for c in per_case if c["prior_shape"] is not None]
        kinds = ("sphere", "cylinder", "box")
        summary["views_fitted"] = {k: sum(c["prior_shape"] == k for c in fitted) for k in kinds}
        if learned_errors and fitted:
            summary["fitted_views_prior_better"] = int(
                sum(c["prior_abs_median_mm"] < c["learned_abs_median_mm"] for c in fitted)
            )
            summary["fitted_views_learned_abs_median_mm"] = float(
                np.median([c["learned_abs_median_mm"] for c in fitted])
            )
            summary["fitted_views_prior_abs_median_mm"] = float(np.median([c["prior_abs_median_mm"] for c in fitted]))
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "completion.json").write_text(json.dumps({"summary": summary, "cases": per_case}, indent=1))
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
