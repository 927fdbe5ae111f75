"""What the caller's controls cost and deliver, on the unbiased benchmark cases: contact regions,
avoid regions and k = 4 distinct grasps, each scored against the whole mesh (the paper's protocol,
the six-direction hold test, force closure).

    python bench/controls.py --workers 2 --out bench/results/controls_v1 [--limit N]

Rows, one grasp per case unless said (shipped weights, the service's defaults):

- **plain**: one map, the answer (the reference every row is paired with);
- **contact region**: the half of the object on the positive side of its longest principal axis
  (a per-point mask, as a caller would send it); *in region* = every fingertip pad within 1 cm of
  a region point;
- **avoid region**: that half kept clear (the other half's points more than 1 cm past the
  centre); *clear* = the hand 5 mm or more from every avoid point;
- **k = 4**: four maps and up to four distinct grasps; each rank's success is scored over every
  case (a rank a case did not fill counts as a failure), with the grasps' diversity.

The regions come from the object's shape alone (its principal axis, the sign fixed by the third
moment so a rotated object gets the rotated region): no method's result chooses them.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

ROWS = ("plain", "contact region", "avoid region")
K = 4
_STATE: dict = {}


def _init(threads: int) -> None:
    import torch

    from model.hand.asset import load_hand_asset
    from model.pipeline import GraspPipeline

    torch.set_num_threads(threads)
    _STATE["pipe"] = GraspPipeline.from_weights(load_hand_asset("builtin"))


def halves(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N,) bool each: the positive half along the longest principal axis, and the points more
    than 1 cm on the other side of the centre."""
    x = points - points.mean(0)
    axis = np.linalg.svd(x, full_matrices=False)[2][0]
    t = x @ axis
    if (t**3).sum() < 0:
        t = -t
    return t >= 0, t < -0.01


def _scores(pipe, vertices: np.ndarray, mesh) -> dict:
    from model.evaluation import EvaluationConfig, evaluate_grasp

    m = evaluate_grasp(vertices, pipe.asset.faces, mesh.vertices, mesh.faces, config=EvaluationConfig(hold_test=True))
    return {"success": bool(m.success), "strict": bool(m.strict_success), "closure": bool(m.force_closure)}


def run_case(job: tuple[str, int, int]) -> dict:
    from scipy.spatial import cKDTree

    from model.benchmark import BenchmarkCase, BenchmarkConfig, case_object
    from model.cloud_options import CloudOptions
    from model.contact.regions import AVOID_CLEARANCE_M, PointRegion
    from model.dcog.config import DCoGConfig
    from model.hand.topology import FINGERS

    object_id, seed, points = job
    pipe = _STATE["pipe"]
    mesh, pts = case_object(BenchmarkCase(object_id, seed), BenchmarkConfig(points=points))
    top, bottom = halves(pts)
    cfg = DCoGConfig(seed=0)
    out: dict = {"case": f"{object_id}@{seed}", "rows": {}}
    t0 = time.perf_counter()
    g = pipe.grasp(pts, config=cfg)
    out["rows"]["plain"] = _scores(pipe, g.vertices, mesh)
    region = PointRegion.of({"mask": top}, "contact_region")
    g = pipe.grasp(pts, config=cfg, cloud=CloudOptions(contact_region=region))
    tree = cKDTree(pts[top])
    pads = [tree.query(g.vertices[pipe.regions.tips[f]])[0].min() for f in FINGERS]
    out["rows"]["contact region"] = dict(_scores(pipe, g.vertices, mesh), in_region=bool(max(pads) <= 0.01))
    region = PointRegion.of({"mask": bottom}, "avoid_region")
    g = pipe.grasp(pts, config=cfg, cloud=CloudOptions(avoid_region=region))
    clear = g.best.candidate.avoid_clearance
    out["rows"]["avoid region"] = dict(
        _scores(pipe, g.vertices, mesh), clear=bool(clear >= AVOID_CLEARANCE_M), clearance_mm=clear * 1e3
    )
    g = pipe.grasp(pts, config=cfg, n_samples=K, n_grasps=K)
    out["k"] = {
        "ranks": [_scores(pipe, c.vertices, mesh) for c in g.grasps],
        "diversity": g.diversity,
    }
    out["seconds"] = time.perf_counter() - t0
    return out


def report(results: list[dict], out: Path) -> str:
    from model.evaluation.summary import wilson_interval

    n = len(results)

    def pct(k: int) -> str:
        lo, hi = wilson_interval(k, n)
        return f"{100 * k / n:.1f} ({100 * lo:.0f}-{100 * hi:.0f})"

    def paired(key: str, row: str) -> str:
        from model.evaluation.summary import paired_difference

        a = [r["rows"][row][key] for r in results]
        b = [r["rows"]["plain"][key] for r in results]
        d, (lo, hi) = paired_difference(a, b)
        return f"{100 * d:+.1f} ({100 * lo:+.0f} to {100 * hi:+.0f})"

    lines = [
        "# Controls: regions and k distinct grasps",
        "",
        f"{n} cases of `model/benchmark_cases.json` (test-split objects, each scaled and posed from its own seed), "
        "3000 points each, shipped weights, DCoG defaults; every grasp scored against the whole mesh. Rates with "
        "95 % Wilson intervals; Δ is paired against 'plain' on the same cases (Newcombe).",
        "",
        "| row | success % | strict % | force closure % | Δ success | Δ strict | control kept % |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in ROWS:
        s = [sum(r["rows"][row][k] for r in results) for k in ("success", "strict", "closure")]
        kept = ""
        if row == "contact region":
            kept = pct(sum(r["rows"][row]["in_region"] for r in results)) + " in region"
        if row == "avoid region":
            kept = pct(sum(r["rows"][row]["clear"] for r in results)) + " clear by 5 mm"
        d = ("", "") if row == "plain" else (paired("success", row), paired("strict", row))
        lines.append(f"| {row} | {pct(s[0])} | {pct(s[1])} | {pct(s[2])} | {d[0]} | {d[1]} | {kept} |")
    clear = [r["rows"]["avoid region"]["clearance_mm"] for r in results]
    lines += [
        "",
        f"Avoid clearance: median {np.median(clear):.1f} mm, minimum {np.min(clear):.1f} mm.",
        "",
        f"k = {K} (four maps, up to four grasps whose fingertips lie 2 cm apart on average), each rank over all "
        f"{n} cases (a rank a case did not fill is a failure):",
        "",
        "| rank | filled % | success % | strict % | force closure % |",
        "|---|---|---|---|---|",
    ]
    for k in range(K):
        got = [r["k"]["ranks"][k] for r in results if len(r["k"]["ranks"]) > k]
        s = [sum(g[m] for g in got) for m in ("success", "strict", "closure")]
        lines.append(f"| {k + 1} | {pct(len(got))} | {pct(s[0])} | {pct(s[1])} | {pct(s[2])} |")
    anyk = [any(g["success"] for g in r["k"]["ranks"]) for r in results]
    div = [r["k"]["diversity"] for r in results if r["k"]["diversity"]]
    lines += [
        "",
        f"At least one of the k grasps succeeds: {pct(sum(anyk))}. Distinct grasps per case: median "
        f"{np.median([len(r['k']['ranks']) for r in results]):.0f}. Tip spread (mean fingertip distance between "
        f"grasps): median {np.median([d['tip_spread'] for d in div]) * 100:.1f} cm; GraspTTA cluster entropy "
        f"(k = 2 clusters, at most {np.log(2):.2f}): median {np.median([d['cluster_entropy'] for d in div]):.2f}.",
        "",
        f"Median {np.median([r['seconds'] for r in results]):.0f} s per case for all rows (7 DCoG runs and 7 "
        "scorings).",
    ]
    text = "\n".join(lines) + "\n"
    (out / "report.md").write_text(text)
    return text


def main() -> int:
    from tqdm import tqdm

    from model.benchmark_cases import load_case_list

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--limit", type=int, default=None)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--points", type=int, default=3000)
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cases = load_case_list()[: args.limit]
    done_file = out / "results.jsonl"
    done = [json.loads(line) for line in done_file.read_text().splitlines()] if done_file.exists() else []
    have = {r["case"] for r in done}
    todo = [(o, s, args.points) for o, s in cases if f"{o}@{s}" not in have]
    with mp.get_context("spawn").Pool(args.workers, initializer=_init, initargs=(args.threads,)) as pool:
        with done_file.open("a") as f:
            for r in tqdm(pool.imap(run_case, todo), total=len(todo), desc="cases"):
                f.write(json.dumps(r) + "\n")
                f.flush()
                done.append(r)
    order = {f"{o}@{s}": i for i, (o, s) in enumerate(cases)}
    results = sorted((r for r in done if r["case"] in order), key=lambda r: order[r["case"]])
    print(report(results, out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
