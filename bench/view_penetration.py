"""Where the answers of one-camera-view runs go into the real object: which part of the hand, and
where that lies as the camera saw it. Over every case of a committed list (none chosen by how it
fared), the benchmark's "partial view + camera" row is run and each answer's hand vertices more
than 2 mm inside the whole mesh are sorted

- by hand part: palm, or a finger's base, middle or tip segment (the joint that moves the
  vertex most, from the hand's skinning weights);
- by place, in the depth image DCoG builds (:class:`model.dcog.occlusion.OcclusionGrid`, with
  the benchmark's guess of the back, the shipped learned one by default): ``front`` of the seen
  surface, inside the occupied ``slab`` (within its 3 mm tolerance), ``behind the back`` the slab
  guesses, ``outside the outline`` of what was seen, or in a ``gap between seen points``: an
  empty cell inside the silhouette (the filled cells closed by two cells, holes filled), where
  the slab holds nothing (bench/results/occlusion_grid_v1).

For vertices outside the outline, the camera's ray through the vertex is cast on the mesh: how
far its first hit lies from the nearest seen point says whether the object there was in view but
not among the points (surface seen at a grazing angle), or hidden.

    python bench/view_penetration.py --cases bench/results/validation_all/cases.json --out DIR

Prints the tables and writes ``penetration.json``. Slow: a benchmark row plus a signed-distance
query per answer (about 5 min for 78 cases with 2 workers).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

#: A vertex this far inside the mesh counts as penetrating (the protocol's voxels are 5 mm).
INSIDE_M = 0.002
ROW = "partial view + camera"
PLACES = ("front", "slab", "behind the back", "outside the outline", "gap between seen points")
#: MANO's joint order after the wrist: index, middle, pinky, ring, thumb, three joints each.
JOINT_FINGERS = ("index", "middle", "pinky", "ring", "thumb")
SEGMENTS = ("base", "middle", "tip")


def part_names(weights: np.ndarray) -> np.ndarray:
    """weights: (V, 16) skinning weights -> (V,) 'palm' or '<finger> <segment>'."""
    j = weights.argmax(1)
    names = ["palm"] + [f"{f} {s}" for f in JOINT_FINGERS for s in SEGMENTS]
    return np.asarray(names, dtype=object)[j]


def places(v: np.ndarray, seen: np.ndarray, camera: np.ndarray, back: np.ndarray | None = None) -> np.ndarray:
    """v: (V, 3) hand vertices; seen: (N, 3) what the camera saw; camera: (3,); back: (M, 3) the
    guessed back DCoG read (None: the rim sphere's), metres, one frame -> (V,) each vertex's place
    in the occupancy DCoG reads (PLACES)."""
    import torch

    from model.dcog.occlusion import SURFACE_TOLERANCE_M, DepthImage, OcclusionGrid

    image, _ = DepthImage.of(seen, camera)
    grid = OcclusionGrid.build(seen, camera, dtype=torch.float64, back=back)
    q = (v - image.camera) @ image.rotation.T
    ij, inside = image.cells(q)
    front = np.where(inside, grid.depth.numpy()[ij[:, 0], ij[:, 1]], np.inf)
    back = np.where(inside, grid.back.numpy()[ij[:, 0], ij[:, 1]], -np.inf)
    z = q[:, 2]
    out = np.where(z < front, PLACES[0], np.where(z <= back + SURFACE_TOLERANCE_M, PLACES[1], PLACES[2]))
    from scipy import ndimage

    filled = np.isfinite(grid.depth.numpy())
    silhouette = ndimage.binary_fill_holes(ndimage.binary_closing(np.pad(filled, 3), iterations=2))[3:-3, 3:-3]
    empty = np.where(inside & silhouette[ij[:, 0], ij[:, 1]], PLACES[4], PLACES[3])
    return np.where(np.isfinite(front), out, empty).astype(object)


def main() -> None:
    import trimesh
    from scipy.spatial import cKDTree
    from tqdm import tqdm

    from model.benchmark import BenchmarkCase, BenchmarkConfig, case_view, run_benchmark
    from model.benchmark_cases import CASES_PATH, load_case_list
    from model.completion.weights import LearnedCompletion
    from model.dcog.occlusion import ray_completion
    from model.hand.asset import load_hand_asset
    from model.weights import resolve_weights

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", default=str(CASES_PATH))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    cfg = BenchmarkConfig(variants=(ROW,), workers=args.workers, threads=1)
    cases = [BenchmarkCase(o, s) for o, s in load_case_list(args.cases)]
    bar = tqdm(total=len(cases), desc="grasps", unit="case")
    records = run_benchmark(cases, cfg, progress=lambda done, total: bar.update(done - bar.n))
    bar.close()
    path = resolve_weights(cfg.completion_weights, "completion")
    guess = None if path is None else LearnedCompletion.load(path)
    parts = part_names(load_hand_asset(cfg.hand_model).weights)
    by_key = {c.key: c for c in cases}
    per_case, counts, failing = [], Counter(), Counter()
    for rec in tqdm(records, desc="penetration", unit="case"):
        case = by_key[rec.case]
        mesh, seen, scene, _ = case_view(case, cfg, "partial camera")
        v = rec.hand_vertices.astype(np.float64)
        inside = trimesh.proximity.signed_distance(mesh, v) > INSIDE_M
        where = places(v, seen, scene.camera, ray_completion(seen, scene.camera, 1.0, guess))
        c = Counter(zip(parts[inside], where[inside], strict=True))
        counts.update(c)
        fails = rec.metrics["volume_cm3"] >= cfg.evaluation.success_volume_cm3
        if fails:
            failing.update(c)
        outside = np.flatnonzero(inside & (where == PLACES[3]))
        gap_mm = None
        if len(outside):
            rays = v[outside] - scene.camera
            rays /= np.linalg.norm(rays, axis=1, keepdims=True)
            hits, _, _ = mesh.ray.intersects_location(
                np.repeat(scene.camera[None], len(rays), 0), rays, multiple_hits=False
            )
            if len(hits):
                gap_mm = float(np.median(cKDTree(seen).query(hits)[0])) * 1000
        per_case.append(
            {
                "case": rec.case,
                "volume_cm3": rec.metrics["volume_cm3"],
                "penetration_failure": bool(fails),
                "inside_vertices": int(inside.sum()),
                "by_place": {p: int((where[inside] == p).sum()) for p in PLACES},
                "outline_hit_to_seen_mm": gap_mm,
            }
        )

    def table(c: Counter, title: str) -> list[str]:
        total = sum(c.values()) or 1
        rows = [f"{title}: {sum(c.values())} vertices", "| part | " + " | ".join(PLACES) + " | all |"]
        rows.append("|---" * (len(PLACES) + 2) + "|")
        for part in sorted({p for p, _ in c}, key=lambda p: -sum(n for (q, _), n in c.items() if q == p)):
            n = [c[part, place] for place in PLACES]
            rows.append(f"| {part} | " + " | ".join(f"{k / total:.0%}" for k in n) + f" | {sum(n) / total:.0%} |")
        n = [sum(k for (_, w), k in c.items() if w == place) for place in PLACES]
        rows.append("| all | " + " | ".join(f"{k / total:.0%}" for k in n) + " | 100% |")
        return rows

    gaps = [p["outline_hit_to_seen_mm"] for p in per_case if p["penetration_failure"] and p["outline_hit_to_seen_mm"]]
    lines = table(counts, "every answer") + [""] + table(failing, "answers over the volume limit")
    if gaps:
        lines.append(
            "\noutside the outline, in the answers over the volume limit: the ray's first hit on the mesh lies "
            f"a median {np.median(gaps):.1f} mm (per case, range {min(gaps):.1f}-{max(gaps):.1f}) from the "
            "nearest seen point"
        )
    print("\n".join(lines))
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "penetration.md").write_text("\n".join(lines) + "\n")
    (args.out / "penetration.json").write_text(
        json.dumps({"cases": args.cases, "row": ROW, "inside_m": INSIDE_M, "per_case": per_case}, indent=1)
    )


if __name__ == "__main__":
    main()
