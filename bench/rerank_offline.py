"""Which of one DCoG run's candidates to answer with: DCoG's own rule or the classifier's heads.

DCoG optimizes from several palm directions and answers with the candidate of lowest E_pen above
the threshold (the paper's rule, rank 0 in the data engine's log). The data engine judged every
candidate with the protocol and the six-direction hold test, so its logs tell, per attempt, what
each way of choosing would have got. This script takes the attempts of the validation objects
(the split every training run uses: no classifier saw them), poses each candidate's hand, scores
it with the classifier, and compares the picks:

- rule: DCoG's rank-0 candidate;
- hold head / success head: the candidate the head finds most likely;
- hold head, survivors: the same among the candidates that ran every iteration (ranks below
  ``--survivors``, the directions successive halving kept), which is what a live run can choose
  from without trusting a hand left a fifth of the way through;
- random: the mean over an attempt's candidates; any: whether some candidate would do.

Rates over attempts with 95 % Wilson intervals, and the head's paired difference to the rule.
With ``--view``, the heads judge each attempt's candidates on what one camera would have seen of
its object (the benchmark's random camera, seeded by the attempt) with the back guessed along
the rays, as the service reads a view with a camera; the outcomes stay those on the whole object.
The candidates were made on the whole cloud, so this isolates the choosing from the view's
effect on DCoG. Attempts made on a camera's view (``graingrasp data make --view camera``) are
judged on the very cloud their run grasped, that view with its guessed back, with or without
``--view``.

    python bench/rerank_offline.py --data /work/data/synthetic_v3 --classifier /work/runs/clf/best.pt
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", nargs="+", required=True, help="`graingrasp data make` run directories")
    ap.add_argument("--classifier", required=True, help="classifier weights with the hold head")
    ap.add_argument("--val-fraction", type=float, default=0.1)
    ap.add_argument("--survivors", type=int, default=3, help="how many directions ran to the end (prune keep)")
    ap.add_argument("--view", action="store_true", help="judge on one camera's completed view of each object")
    ap.add_argument("--out", default=None, help="write the table and figures as JSON here")
    args = ap.parse_args()
    torch.set_num_threads(1)
    from model.classifier.weights import load_weights
    from model.data.engine import attempt_view, completed_view, posed_object, read_log
    from model.data.splits import is_validation_object
    from model.dcog.occlusion import ray_completion
    from model.evaluation.summary import paired_difference, wilson_interval
    from model.hand.asset import load_hand_asset
    from model.hand.layer import HandLayer
    from model.objects.views import camera_view

    clf = load_weights(args.classifier)
    if not clf.model.cfg.hold_head:
        raise SystemExit("this classifier has no hold head")
    recs = [r for d in args.data for r in read_log(Path(d))]
    recs = [r for r in recs if len(r["candidates"]) >= 2 and is_validation_object(r["object_id"], args.val_fraction)]
    recs = [r for r in recs if all(c.get("strict_success") is not None for c in r["candidates"])]
    layer = HandLayer(load_hand_asset("builtin"))
    keys = ("strict_success", "success", "force_closure")
    pick_names = ("rule", "hold head", "hold head, survivors", "success head")
    picks: dict[str, dict[str, list]] = {p: {k: [] for k in keys} for p in pick_names}
    rand = {k: [] for k in keys}
    anyc = {k: [] for k in keys}
    for r in tqdm(recs, desc="attempts", unit="attempt"):
        mesh, pts, _, _ = posed_object(r["object_id"], r["seed"], 3000)
        if "view" in r:
            v = attempt_view(mesh, r["seed"], 3000)[0]
            pts = completed_view(v.points, v.camera)
        elif args.view:
            v = camera_view(mesh, 3000, r["seed"])
            pts = np.concatenate([v.points, ray_completion(v.points, v.camera)])
        cs = r["candidates"]
        mano = {k: torch.tensor(np.array([c["mano"][k] for c in cs]), dtype=torch.float32) for k in cs[0]["mano"]}
        with torch.no_grad():
            hands = layer(**mano, return_normals=False).vertices.double().numpy()
        c0 = pts.mean(0)
        net = clf.energy(len(pts), seed=0)
        hand_t = torch.as_tensor(hands[:, clf.hand_ids] - c0, dtype=torch.float32)
        pts_t = torch.as_tensor(pts - c0, dtype=torch.float32)
        with torch.no_grad():
            z = clf.model.logits(hand_t, pts_t[net.obj_idx]).numpy()
        ranks = np.array([c["rank"] for c in cs])
        chosen = {
            "rule": int(np.argmin(ranks)),
            "hold head": int(np.argmax(z[:, 1])),
            "hold head, survivors": int(np.argmax(np.where(ranks < args.survivors, z[:, 1], -np.inf))),
            "success head": int(np.argmax(z[:, 0])),
        }
        for p, i in chosen.items():
            for k in keys:
                picks[p][k].append(bool(cs[i][k]))
        for k in keys:
            vals = [bool(c[k]) for c in cs]
            rand[k].append(float(np.mean(vals)))
            anyc[k].append(any(vals))
    n = len(recs)
    table = {"attempts": n, "objects": len({r["object_id"] for r in recs}), "rows": {}}
    print(f"{n} attempts of {table['objects']} validation objects; rates %, 95 % intervals; Δ vs rule, paired")
    print(f"| pick | {' | '.join(keys)} | {' | '.join('Δ ' + k for k in keys)} |")
    for p, vals in picks.items():
        row = {}
        cells, deltas = [], []
        for k in keys:
            s = int(np.sum(vals[k]))
            lo, hi = wilson_interval(s, n)
            d, (dlo, dhi) = paired_difference(vals[k], picks["rule"][k])
            row[k] = {"rate": 100 * s / n, "interval": [100 * lo, 100 * hi], "vs_rule": [100 * d, 100 * dlo, 100 * dhi]}
            cells.append(f"{100 * s / n:.1f} ({100 * lo:.0f}-{100 * hi:.0f})")
            deltas.append("" if p == "rule" else f"{100 * d:+.1f} ({100 * dlo:+.0f} to {100 * dhi:+.0f})")
        table["rows"][p] = row
        print(f"| {p} | {' | '.join(cells)} | {' | '.join(deltas)} |")
    for name, vals in (("random", rand), ("any", anyc)):
        table["rows"][name] = {k: {"rate": 100 * float(np.mean(vals[k]))} for k in keys}
        print(f"| {name} | {' | '.join(f'{100 * float(np.mean(vals[k])):.1f}' for k in keys)} | | | |")
    if args.out:
        Path(args.out).write_text(json.dumps(table, indent=1))


if __name__ == "__main__":
    main()
