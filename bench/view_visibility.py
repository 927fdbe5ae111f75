"""How faithfully the benchmark's simulated camera (hidden-point removal, :mod:`model.objects.views`)
keeps what a ray-casting camera would see, over a committed case list's views (the benchmark's
own cameras and dense samples).

For each view, the dense surface sample is marked visible by HPR (with the facing test the
benchmark applies) and by casting the camera's ray to every sample point (visible when the first
hit is the point itself, within 0.1 % of the object's diagonal). Precision: the share of HPR's
points that are truly visible; recall: the share of truly visible points HPR keeps. For the missed
ones, the incidence |cos| between the ray and the surface normal says whether they were seen at a
grazing angle, where real depth sensors lose returns too.

    python bench/view_visibility.py --cases bench/results/validation_all/cases.json --limit 25 --out DIR

Slow without embree (about 20 s a view): ``--limit`` takes the list's first cases.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

#: Below this incidence |cos| (72.5 degrees) a ray grazes the surface.
GRAZING_COS = 0.3


def main() -> None:
    import trimesh
    from tqdm import tqdm

    from model.benchmark import BenchmarkCase, BenchmarkConfig, case_object, view_seed
    from model.benchmark_cases import CASES_PATH, load_case_list
    from model.objects.views import OVERSAMPLE, random_camera, visible_mask

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", default=str(CASES_PATH))
    ap.add_argument("--limit", type=int, default=0, help="the list's first this many cases (0: all)")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    cfg = BenchmarkConfig()
    cases = load_case_list(args.cases)
    rows = []
    for object_id, seed in tqdm(cases[: args.limit or None], desc="views", unit="case"):
        case = BenchmarkCase(object_id, seed)
        mesh, _ = case_object(case, cfg)
        # The same draws, in the same order, as model.objects.views.camera_view.
        rng = np.random.default_rng(view_seed(cfg, case.seed))
        cam = random_camera(mesh, rng)
        dense, face = trimesh.sample.sample_surface(mesh, OVERSAMPLE * cfg.points, seed=int(rng.integers(2**31)))
        normal = mesh.face_normals[face]
        facing = np.einsum("ij,ij->i", normal, cam - dense) > 0
        hpr = visible_mask(dense, cam) & facing
        ray = dense - cam
        dist = np.linalg.norm(ray, axis=1)
        ray /= dist[:, None]
        hits, which, _ = mesh.ray.intersects_location(np.repeat(cam[None], len(ray), 0), ray, multiple_hits=False)
        first = np.full(len(ray), np.inf)
        np.fmin.at(first, which, np.linalg.norm(hits - cam, axis=1))
        truth = facing & (first >= dist - 1e-3 * float(np.linalg.norm(mesh.extents)))
        cos = np.abs(np.einsum("ij,ij->i", normal, ray))
        missed = truth & ~hpr
        rows.append(
            {
                "case": case.key,
                "hpr_fraction": float(hpr.mean()),
                "visible_fraction": float(truth.mean()),
                "precision": float((hpr & truth).sum() / max(hpr.sum(), 1)),
                "recall": float((hpr & truth).sum() / max(truth.sum(), 1)),
                "missed_grazing": float((cos[missed] < GRAZING_COS).mean()) if missed.any() else None,
            }
        )
    med = {k: float(np.median([r[k] for r in rows if r[k] is not None])) for k in rows[0] if k != "case"}
    lines = [
        f"{len(rows)} views: HPR keeps {med['hpr_fraction']:.0%} of the surface (median), ray casting sees "
        f"{med['visible_fraction']:.0%}; precision {med['precision']:.3f}, recall {med['recall']:.3f} "
        f"(lowest {min(r['recall'] for r in rows):.3f}); of the visible points HPR misses, a median "
        f"{med['missed_grazing']:.0%} are seen at a grazing angle (|cos| < {GRAZING_COS})"
    ]
    print(lines[0])
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "visibility.md").write_text("\n".join(lines) + "\n")
    (args.out / "visibility.json").write_text(json.dumps({"cases": args.cases, "views": rows, "median": med}, indent=1))


if __name__ == "__main__":
    main()
