"""Written benchmark runs judged again by today's naturalness verdict, from their MANO parameters.

The verdict's self-penetration once counted any skin inside the hand; it now counts crossings
only (a finger through another finger or the palm) and reports the fold of a flexed joint's skin
into the next segment apart (:func:`model.evaluation.naturalness.crossing_and_fold`). This
script re-measures every record of the given runs and rows with the current code, so that rows
written before the change compare with rows written after, and prints per row: natural, crossing
> 3 mm and fold > 3 mm, with 95 % Wilson intervals, and the old verdict's natural share. With
``--picture`` it draws hands whose old measure fired, penetrating skin marked (red: crossing,
orange: fold), chosen by a seeded draw before any measure is read.

    python bench/remeasure_naturalness.py RUN/results.json ... --variants "geometric maps" --out DIR
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from tqdm import tqdm


def marked_skin(mano: dict, asset) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vertices (V, 3), crossing vertex ids, fold vertex ids) of one posed hand: the skin more
    than 1 mm inside the hand, split as the verdict splits it (:func:`sunk_skin`)."""
    import torch

    from model.evaluation.naturalness import closed_hand_parts, sunk_skin
    from model.hand.layer import HandLayer

    out = HandLayer(asset, dtype=torch.float64)(**{k: torch.tensor([v], dtype=torch.float64) for k, v in mano.items()})
    v, n = out.vertices[0].numpy(), out.normals[0].numpy()
    ids, depth, fold = sunk_skin(*closed_hand_parts(v, n, asset))
    deep = (depth > 1e-3) & (ids < len(v))
    return v, ids[deep & ~fold], ids[deep & fold]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("results", nargs="+", help="results.json files of `graingrasp bench grasp` runs")
    ap.add_argument("--variants", required=True, help="comma-separated row names")
    ap.add_argument("--label", default=None, help="a name for this set of runs in the output")
    ap.add_argument("--out", required=True)
    ap.add_argument("--picture", type=int, default=0, help="draw this many hands whose old measure fired")
    args = ap.parse_args()

    import torch

    from model.benchmark_sheet import case_mesh
    from model.evaluation.naturalness import naturalness_from_mano
    from model.evaluation.summary import wilson_interval
    from model.hand.asset import load_hand_asset
    from model.hand.regions import hand_regions

    torch.set_num_threads(1)
    asset = load_hand_asset("builtin")
    regions = hand_regions(asset)
    variants = [v.strip() for v in args.variants.split(",")]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows: dict[str, list[dict]] = {v: [] for v in variants}
    for path in args.results:
        for r in tqdm(json.loads(Path(path).read_text())["records"], desc=Path(path).parent.name, unit="grasp"):
            if r["variant"] not in rows or not r.get("mano"):
                continue
            mesh = case_mesh(r["object_id"], r["seed"])
            now = naturalness_from_mano(_mano(r["mano"]), asset, mesh.vertices, mesh.faces, regions=regions)
            # The old measure is the deepest sunk skin of either kind; the old verdict also failed
            # a grasp on it.
            whole = max(now.self_penetration_mm, now.fold_mm)
            rows[r["variant"]].append(
                {
                    "case": r["case"],
                    "mano": r["mano"],
                    "old_natural": bool(now.natural and whole <= now.config.self_penetration_max_mm),
                    "old_self_penetration_mm": float(whole),
                    "natural": now.natural,
                    "crossing_mm": now.self_penetration_mm,
                    "fold_mm": now.fold_mm,
                    "reasons": list(now.reasons),
                }
            )
    table = {}
    for v, rs in rows.items():
        n = len(rs)

        def pct(flags, n=n):
            k = int(sum(flags))
            return [100 * k / max(n, 1), [100 * x for x in wilson_interval(k, n)]]

        table[v] = {
            "grasps": n,
            "natural_before": pct(r["old_natural"] for r in rs),
            "natural": pct(r["natural"] for r in rs),
            "old_self_penetration_over_3mm": pct(r["old_self_penetration_mm"] > 3 for r in rs),
            "crossing_over_3mm": pct(r["crossing_mm"] > 3 for r in rs),
            "fold_over_3mm": pct(r["fold_mm"] > 3 for r in rs),
        }
        t = table[v]
        print(
            f"{args.label or ''} {v}: {n} grasps; natural {t['natural'][0]:.1f} ({t['natural'][1][0]:.0f}-"
            f"{t['natural'][1][1]:.0f}) [old verdict {t['natural_before'][0]:.1f}]; crossing > 3 mm "
            f"{t['crossing_over_3mm'][0]:.1f}, fold > 3 mm {t['fold_over_3mm'][0]:.1f} "
            f"[old measure > 3 mm {t['old_self_penetration_over_3mm'][0]:.1f}]"
        )
    (out / "remeasured.json").write_text(json.dumps({"label": args.label, "table": table, "rows": rows}, indent=1))
    if args.picture:
        _picture([r for rs in rows.values() for r in rs if r["old_self_penetration_mm"] > 3], asset, args, out)


def _mano(d: dict):
    from model.dcog.generate import ManoParams

    return ManoParams(*(np.asarray(d[k]) for k in ("global_orient", "hand_pose", "betas", "transl")))


def _picture(fired: list[dict], asset, args, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rng = np.random.default_rng(0)
    pick = sorted(rng.choice(len(fired), min(args.picture, len(fired)), replace=False))
    cols = min(3, len(pick))
    rows = -(-len(pick) // cols)
    fig = plt.figure(figsize=(4.4 * cols, 4.4 * rows))
    for k, i in enumerate(pick):
        r = fired[i]
        v, crossing, fold = marked_skin(r["mano"], asset)
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        ax.plot_trisurf(*v.T, triangles=asset.faces, color=(0.85, 0.85, 0.85), alpha=0.25, linewidth=0)
        ax.scatter(*v[fold].T, s=6, c="orange")
        ax.scatter(*v[crossing].T, s=6, c="red")
        ax.set_title(
            f"{r['case'].split('@')[0].removeprefix('real/')}\nold {r['old_self_penetration_mm']:.1f} mm: "
            f"crossing {r['crossing_mm']:.1f}, fold {r['fold_mm']:.1f}",
            fontsize=10,
        )
        lo, hi = v.min(0), v.max(0)
        c, h = (lo + hi) / 2, (hi - lo).max() / 2
        ax.set_xlim(c[0] - h, c[0] + h), ax.set_ylim(c[1] - h, c[1] + h), ax.set_zlim(c[2] - h, c[2] + h)
        ax.set_axis_off()
    fig.suptitle(
        "Skin more than 1 mm inside the hand\nred: a crossing (counted); orange: a flexed joint's fold (reported apart)"
    )
    fig.tight_layout()
    fig.savefig(out / "crossing_and_fold.png", dpi=110)


if __name__ == "__main__":
    main()
