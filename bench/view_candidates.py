"""Every candidate of a one-camera-view run, scored: how often a run holds a grasp that passes,
and what the answer rule gives up against that.

Over every case of a committed list (none chosen by how it fared), the benchmark's "partial view
+ camera" run is made once (the shipped weights and completion, one CVAE map, DCoG's six palm
directions, three of them finished by successive halving), and each of its candidates, finished
or not, is scored against the whole mesh with the paper's protocol, the six-direction hold test
and force closure. Beside each candidate it keeps what an answer rule could read at run time: the
view classifier's hold and success probabilities, DCoG's energies, and the hand itself.

    python bench/view_candidates.py --cases bench/results/validation_all/cases.json --out DIR

Writes ``candidates.json`` (one row per candidate) and ``hands.npz`` (each case's seen points,
guessed back, camera and candidate hands, metres, so that other rules can be read offline), and
prints how often the rule's answer, the best finished candidate and the best candidate pass.
About 8 min for 78 cases with 2 workers.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

ROW = "partial view + camera"
VIEW = "partial camera"


def _case(job):
    from model.benchmark import _STATE, case_view
    from model.cloud_options import CloudOptions
    from model.evaluation.metrics import evaluate_grasp
    from model.ranking import candidate_probabilities

    case, cfg = job
    pipe = _STATE["pipeline"]
    mesh, pts, scene, _ = case_view(case, cfg, VIEW)
    res = pipe.run(pts, config=cfg.dcog, source="cvae", answer="dcog", cloud=CloudOptions(scene))
    cloud = pts if res.cloud is None else res.cloud
    judge = pipe.judge(True)
    p_hold = candidate_probabilities(judge, cloud, res, cfg.dcog.seed, "hold")
    p_success = candidate_probabilities(judge, cloud, res, cfg.dcog.seed, "success")
    rows = []
    for k, c in enumerate(res.candidates):
        m = evaluate_grasp(c.vertices, _STATE["asset"].faces, mesh.vertices, mesh.faces, config=cfg.evaluation)
        rows.append(
            {
                "case": case.key,
                "dcog_rank": k,
                "direction": c.direction,
                "finished": c.pruned_at is None,
                "p_hold": float(p_hold[k]),
                "p_success": float(p_success[k]),
                "energies": c.energies,
                "metrics": m.as_dict(),
            }
        )
    seen = res.seen or len(cloud)
    hands = {
        "seen": np.asarray(cloud[:seen], np.float32),
        "back": np.asarray(cloud[seen:], np.float32),
        "camera": np.asarray(scene.camera, np.float64),
        "hands": np.stack([c.vertices for c in res.candidates]).astype(np.float32),
    }
    return rows, hands


MEASURES = ("success", "strict_success", "force_closure")
SINKS_CM3 = 5.0


def risk_features(seen: np.ndarray, back: np.ndarray, camera: np.ndarray, hands: np.ndarray) -> dict[str, np.ndarray]:
    """seen: (N, 3), back: (M, 3) the guessed back, camera: (3,), hands: (C, V, 3), metres, one
    frame -> {signal name: (C,)} (the module's docstring lists them)."""
    import torch
    from scipy import ndimage

    from model.dcog.occlusion import OcclusionGrid, occluded_depth

    v = torch.as_tensor(hands, dtype=torch.float64)
    out: dict[str, np.ndarray] = {}
    ray = back.astype(np.float64) - camera
    ray_m = np.linalg.norm(ray, axis=1, keepdims=True)
    for mm in (0, 4, 8):
        # the slab reaches mm past the guessed back along each ray
        deeper = camera + ray * (1 + mm / 1000 / ray_m)
        g = OcclusionGrid.build(seen.astype(np.float64), camera, torch.float64, back=deeper)
        o = occluded_depth(v, g).numpy()
        out[f"slab {mm} mm"], out[f"deep {mm} mm"] = (o**2).sum(1), (o > 0.002).sum(1).astype(np.float64)
        if mm == 0:
            base = g
    front, far = base.depth.numpy(), base.back.numpy()
    seen_cells = np.isfinite(front)
    for k in (1, 2, 3):
        fp = np.ones((2 * k + 1, 2 * k + 1), bool)
        near = ndimage.grey_erosion(np.where(seen_cells, front, 1e9), footprint=fp)
        deep = ndimage.grey_dilation(np.where(seen_cells, far, -1e9), footprint=fp)
        new = ~seen_cells & (near < 1e8)
        g = OcclusionGrid(
            base.camera,
            base.rotation,
            base.origin,
            base.cell,
            torch.as_tensor(np.where(new, near, front)),
            torch.as_tensor(np.where(new, deep, far)),
        )
        out[f"outline {k}"] = (occluded_depth(v, g).numpy() ** 2).sum(1)
    centre = np.concatenate([seen, back]).mean(0)
    w = (camera - centre) / np.linalg.norm(camera - centre)
    u = hands.mean(1) - centre
    out["camera side"] = (u @ w) / np.linalg.norm(u, axis=1)
    return out


def summarize(rows: list[dict], arrays) -> list[str]:
    """The printed report, as lines: the picks' rates, and each signal's rank correlation with
    sinking and its pick (the finished candidate it scores safest)."""
    from scipy.stats import spearmanr

    from model.evaluation.summary import wilson_interval

    by_case: dict[str, list[dict]] = {}
    for r in rows:
        by_case.setdefault(r["case"], []).append(r)
    for case, rs in by_case.items():
        f = risk_features(*(arrays[f"{case}/{k}"] for k in ("seen", "back", "camera", "hands")))
        for i, r in enumerate(rs):
            r["signals"] = {k: float(x[i]) for k, x in f.items()}
    n = len(by_case)
    lines = [f"{n} cases, {len(rows)} candidates; % of cases (Wilson 95 %): success / strict / force closure"]

    def picked(pick) -> str:
        out = []
        for key in MEASURES:
            k = sum(bool(pick(c)["metrics"][key]) for c in by_case.values())
            lo, hi = wilson_interval(k, n)
            out.append(f"{100 * k / n:.1f} ({100 * lo:.0f}-{100 * hi:.0f})")
        return " / ".join(out)

    def finished(c):
        return [x for x in c if x["finished"]]

    lines.append(f"  DCoG's answer:            {picked(lambda c: c[0])}")
    lines.append(f"  hold head's answer:       {picked(lambda c: max(finished(c), key=lambda x: x['p_hold']))}")
    for name, pool_of in (("some finished candidate", finished), ("some candidate", lambda c: c)):
        rates = [100 * np.mean([any(x["metrics"][k] for x in pool_of(c)) for c in by_case.values()]) for k in MEASURES]
        lines.append(f"  {name + ':':25s} " + " / ".join(f"{r:.1f}" for r in rates))
    done = [r for r in rows if r["finished"]]
    sinks = np.array([r["metrics"]["volume_cm3"] >= SINKS_CM3 for r in done])
    lines.append(f"finished candidates: {len(done)}, {sinks.sum()} sink (penetration >= {SINKS_CM3:g} cm3)")
    signals = {"p_hold": lambda r: -r["p_hold"], "p_success": lambda r: -r["p_success"]}
    signals |= {k: (lambda r, k=k: r["signals"][k]) for k in done[0]["signals"] if k != "camera side"}
    signals["camera side"] = lambda r: -r["signals"]["camera side"]
    for name, risk in signals.items():
        rho = spearmanr([risk(r) for r in done], sinks)[0]
        pick = picked(lambda c, risk=risk: min(finished(c), key=risk))
        lines.append(f"  {name:12s} rank correlation of risk with sinking {rho:+.2f}; safest pick {pick}")
    return lines


def main() -> None:
    import multiprocessing as mp

    from tqdm import tqdm

    from model.benchmark import BenchmarkCase, BenchmarkConfig, _init_worker
    from model.benchmark_cases import CASES_PATH, load_case_list
    from model.dcog.config import DCoGConfig

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", default=str(CASES_PATH))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--from", dest="again", action="store_true", help="summarize the run already in --out")
    args = ap.parse_args()
    if args.again:
        rows = json.loads((args.out / "candidates.json").read_text())
        print("\n".join(summarize(rows, np.load(args.out / "hands.npz"))))
        return
    cfg = BenchmarkConfig(
        variants=(ROW,),
        workers=args.workers,
        threads=1,
        seed=args.seed,
        dcog=DCoGConfig(seed=args.seed),
    )
    cases = [BenchmarkCase(o, s) for o, s in load_case_list(args.cases)]
    args.out.mkdir(parents=True, exist_ok=True)
    rows, arrays = [], {}
    ctx = mp.get_context("spawn")
    with ctx.Pool(args.workers, initializer=_init_worker, initargs=(cfg,)) as pool:
        jobs = [(c, cfg) for c in cases]
        for case, (r, h) in tqdm(zip(cases, pool.imap(_case, jobs), strict=True), total=len(jobs), unit="case"):
            rows += r
            for k, a in h.items():
                arrays[f"{case.key}/{k}"] = a
    (args.out / "candidates.json").write_text(json.dumps(rows, indent=1))
    np.savez_compressed(args.out / "hands.npz", **arrays)

    report = summarize(rows, np.load(args.out / "hands.npz"))
    (args.out / "summary.txt").write_text("\n".join(report) + "\n")
    print("\n".join(report))


if __name__ == "__main__":
    main()
