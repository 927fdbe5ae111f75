"""What a shape fit costs per camera request: :func:`model.geometry.primitive_fit.fit_primitive` on
each view of a committed case list (the benchmark's own cameras, no noise), timed on one thread.

    python bench/shape_fit_time.py --cases model/benchmark_cases.json [--repeats 3] [--out FILE]

Prints the median time per view (each view's best of ``--repeats``), over all views and by the
shape kept, and writes them as JSON with ``--out``. Run it alone on the machine: it times a wall
clock.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def main() -> None:
    import torch
    from tqdm import tqdm

    from model.benchmark import BenchmarkCase, BenchmarkConfig, case_view
    from model.benchmark_cases import load_case_list
    from model.dcog.occlusion import camera_frame
    from model.geometry.primitive_fit import fit_primitive

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", required=True)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    torch.set_num_threads(1)
    cfg = BenchmarkConfig(seed=args.seed)
    rows = []
    for object_id, seed in tqdm(load_case_list(args.cases), desc="views", unit="case"):
        _, points, scene, _ = case_view(BenchmarkCase(object_id, seed), cfg, "partial camera")
        q = camera_frame(points, scene.camera)[1]
        best, kind = np.inf, None
        for _ in range(args.repeats):
            t = time.perf_counter()
            fit = fit_primitive(q)
            best = min(best, time.perf_counter() - t)
            kind = None if fit.shape is None else fit.shape.kind
        rows.append({"object_id": object_id, "points": len(q), "kind": kind, "seconds": best})
    summary = {"views": len(rows), "median_s": float(np.median([r["seconds"] for r in rows]))}
    for kind in sorted({str(r["kind"]) for r in rows}):
        sel = [r["seconds"] for r in rows if str(r["kind"]) == kind]
        summary[f"median_s_{kind}"] = float(np.median(sel))
        summary[f"views_{kind}"] = len(sel)
    print(json.dumps(summary, indent=1))
    if args.out:
        args.out.write_text(json.dumps({"summary": summary, "views": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
