"""Scratch probe (release_v1): does opening the answer's fingers a little after DCoG trade sinking
into the unseen object for drops?

Over a committed case list, the benchmark's "complete" and "partial view + camera" rows are run
once each as the benchmark runs them (same seeds, the hold head's answer), and the answer is
scored against the whole mesh as made and with every finger joint's axis-angle scaled by
1 - alpha (alpha = 0 is the answer itself; the hand-pose convention is flat at zero, so this
opens the hand toward flat by that share of each joint's bend).

    python bench/results/release_v1/release_probe.py --cases FILE --seed S --out DIR
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))

#: (name, alpha, which fingers): "all", or "back" (those whose fingertip pad's nearest point of
#: the completed cloud is a guessed back point).
OPENINGS = (
    ("as made", 0.0, "all"),
    ("all 0.01", 0.01, "all"),
    ("all 0.02", 0.02, "all"),
    ("back 0.03", 0.03, "back"),
    ("back 0.06", 0.06, "back"),
)
ROWS = ["partial view + camera"]


def _opened(layer, mano, alpha: float, fingers) -> np.ndarray:
    import torch

    from model.hand.topology import FINGER_JOINTS

    scale = np.ones(45)
    for f in fingers:
        for j in FINGER_JOINTS[f]:
            scale[3 * (j - 1) : 3 * j] = 1.0 - alpha

    def t(a):
        return torch.as_tensor(np.asarray(a, np.float64)[None])

    out = layer(
        global_orient=t(mano.global_orient),
        hand_pose=t(np.asarray(mano.hand_pose) * scale),
        betas=t(mano.betas),
        transl=t(mano.transl),
        return_normals=False,
    )
    return out.vertices[0].detach().cpu().numpy().astype(np.float64)


_LAYER: list = []


def _layer():
    import torch

    from model.benchmark import _STATE
    from model.hand.layer import HandLayer

    if not _LAYER:
        _LAYER.append(HandLayer(_STATE["asset"], dtype=torch.float64))
    return _LAYER[0]


def _case(job):
    from model.benchmark import _STATE, VARIANTS, case_view, variant_config
    from model.evaluation.grasp import evaluate_grasp
    from model.pipeline import weights_for_map

    case, cfg, rows_wanted, openings = job
    pipe = _STATE["pipeline"]
    rows = []
    for name in rows_wanted:
        v = VARIANTS[name]
        mesh, pts, scene, _ = case_view(case, cfg, v.view)
        dcfg = variant_config(cfg.dcog, name)
        if scene is not None:
            res = pipe.run(pts, config=dcfg, source="cvae", answer="dcog", scene=scene)
        else:
            labels = pipe.contact_maps(pts, seed=cfg.seed).labels[0]
            fw, _ = weights_for_map(labels, dcfg.finger_weights)
            res = pipe.run(pts, config=dcfg.with_(finger_weights=fw), contact_map=labels, answer="dcog")
        res = pipe.answer(res, v.answer, pts, cfg.dcog.seed)[0]
        layer = _layer()
        cloud = pts if res.cloud is None else res.cloud
        seen = res.seen or len(cloud)
        tips = {f: res.best.vertices[ids].mean(0) for f, ids in pipe.regions.tips.items()}
        on_back = [f for f, p in tips.items() if np.linalg.norm(cloud - p, axis=1).argmin() >= seen]
        for label, a, which in openings:
            fingers = list(tips) if which == "all" else on_back
            verts = res.best.vertices if a == 0 or not fingers else _opened(layer, res.best.mano, a, fingers)
            m = evaluate_grasp(verts, _STATE["asset"].faces, mesh.vertices, mesh.faces, config=cfg.evaluation)
            d = m.as_dict()
            rows.append(
                {
                    "case": case.key,
                    "row": name,
                    "opening": label,
                    "back_fingers": on_back,
                    **{
                        k: d[k] for k in ("success", "strict_success", "force_closure", "volume_cm3", "displacement_cm")
                    },
                    "hold_directions": d.get("hold_directions"),
                }
            )
    return rows


def main() -> None:
    import multiprocessing as mp

    from tqdm import tqdm

    from model.benchmark import BenchmarkCase, BenchmarkConfig, _init_worker
    from model.benchmark_cases import load_case_list
    from model.dcog.config import DCoGConfig

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", required=True)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--rows", default=None, help="benchmark rows, comma-separated (default: the camera row)")
    ap.add_argument("--alphas", default=None, help="only these uniform openings, comma-separated, beside 'as made'")
    ap.add_argument("--summary", action="store_true", help="only print the table of --out's rows")
    args = ap.parse_args()
    global OPENINGS
    if args.rows:
        ROWS[:] = args.rows.split(",")
    if args.alphas:
        OPENINGS = (OPENINGS[0], *((f"all {a}", float(a), "all") for a in args.alphas.split(",")))
    if args.summary:
        summarise(json.loads((args.out / "rows.json").read_text()))
        return
    cfg = BenchmarkConfig(
        variants=tuple(ROWS),
        workers=args.workers,
        threads=1,
        seed=args.seed,
        view_cvae_weights=None,
        dcog=DCoGConfig(seed=args.seed),
    )
    cases = [BenchmarkCase(o, s) for o, s in load_case_list(args.cases)]
    args.out.mkdir(parents=True, exist_ok=True)
    # Resumable: cases already in rows.json are kept and not run again.
    done_file = args.out / "rows.json"
    rows = json.loads(done_file.read_text()) if done_file.exists() else []
    done = {r["case"] for r in rows}
    cases = [c for c in cases if c.key not in done]
    ctx = mp.get_context("spawn")
    with ctx.Pool(args.workers, initializer=_init_worker, initargs=(cfg,)) as pool:
        for r in tqdm(pool.imap(_case, [(c, cfg, list(ROWS), OPENINGS) for c in cases]), total=len(cases), unit="case"):
            rows += r
            (args.out / "rows.json").write_text(json.dumps(rows))
    summarise(rows)


def summarise(rows: list[dict]) -> None:
    """Each opening's rates, and its paired difference from the answer as made, case by case."""
    from model.evaluation.summary import paired_difference

    for name in ROWS:
        base = {r["case"]: r for r in rows if r["row"] == name and r["opening"] == OPENINGS[0][0]}
        for a, _, _ in OPENINGS:
            rs = {r["case"]: r for r in rows if r["row"] == name and r["opening"] == a}
            keys = sorted(rs)
            parts = []
            for k in ("success", "strict_success", "force_closure"):
                x = [rs[c][k] for c in keys]
                d, (lo, hi) = paired_difference(x, [base[c][k] for c in keys])
                parts.append(f"{100 * np.mean(x):.1f} ({100 * d:+.1f}, {100 * lo:+.0f} to {100 * hi:+.0f})")
            sinks = sum(r["volume_cm3"] >= 5 for r in rs.values())
            drops = sum(r["displacement_cm"] >= 2 for r in rs.values())
            print(f"{name} {a:10s} n={len(keys)}: " + " / ".join(parts) + f"  sinks {sinks} drops {drops}")


if __name__ == "__main__":
    main()
