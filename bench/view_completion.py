"""How well one camera view's unseen back is guessed: along each seen point's ray, the guessed
exit depth (:func:`model.dcog.occlusion.ray_completion`) minus where the ray really leaves the
mesh, over a committed case list's views (the benchmark's own cameras, no noise).

    python bench/view_completion.py --cases bench/results/validation_all/cases.json --out DIR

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
    from model.dcog.occlusion import ray_completion
    from model.objects.views import exit_distances

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", default=str(CASES_PATH))
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    cfg = BenchmarkConfig()
    per_case, errors = [], []
    for object_id, seed in tqdm(load_case_list(args.cases), desc="views", unit="case"):
        mesh, points, scene, _ = case_view(BenchmarkCase(object_id, seed), cfg, "partial camera")
        camera = scene.camera
        pick = np.random.default_rng(0).choice(len(points), RAYS, replace=False)
        back = ray_completion(points, camera)[pick]
        e = np.linalg.norm(back - camera, axis=1) - exit_distances(mesh, camera, points[pick])
        e = e[np.isfinite(e)] * 1000
        errors.append(e)
        per_case.append(
            {
                "object_id": object_id,
                "seed": seed,
                "median_mm": float(np.median(e)),
                "abs_median_mm": float(np.median(np.abs(e))),
            }
        )
    e = np.concatenate(errors)
    summary = {
        "cases": len(per_case),
        "rays": int(len(e)),
        "median_mm": float(np.median(e)),
        "abs_median_mm": float(np.median(np.abs(e))),
        "p10_mm": float(np.percentile(e, 10)),
        "p90_mm": float(np.percentile(e, 90)),
        "within_5mm": float((np.abs(e) < 5).mean()),
        "case_abs_median_mm_median": float(np.median([c["abs_median_mm"] for c in per_case])),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "completion.json").write_text(json.dumps({"summary": summary, "cases": per_case}, indent=1))
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
