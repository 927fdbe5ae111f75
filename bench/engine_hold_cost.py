"""What the data engine saves by not dropping a failed grasp five more times.

The same attempts (the first N training objects, attempt 0, the engine's own seeds), DCoG once
each, then every candidate evaluated twice: with the hold test on every grasp, and only on grasps
that pass the protocol (the engine's setting). Prints seconds per attempt for both, their ratio,
and checks that strict success agrees grasp for grasp.

    python bench/engine_hold_cost.py --attempts 6
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np
import torch


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--attempts", type=int, default=6)
    args = ap.parse_args()
    torch.set_num_threads(1)
    from model.data.engine import EngineConfig, attempt_map, attempt_seed, posed_object
    from model.dcog.generate import generate_grasp
    from model.evaluation.metrics import evaluate_grasp
    from model.hand.asset import load_hand_asset
    from model.hand.layer import HandLayer
    from model.hand.regions import hand_regions
    from model.objects import object_ids

    cfg = EngineConfig(threads=1)
    asset = load_hand_asset(cfg.hand_model)
    layer, regions = HandLayer(asset), hand_regions(asset)
    every = replace(cfg.evaluation, hold_failures=True)
    times = {"every grasp": [], "passing grasps only": []}
    agree = total = failed = 0
    for oid in object_ids("train")[: args.attempts]:
        seed = attempt_seed(cfg.seed, oid, 0)
        mesh, pts, _, _ = posed_object(oid, seed, cfg.points)
        proposal, _ = attempt_map(pts, seed, cfg)
        res = generate_grasp(layer, regions, pts, proposal, config=cfg.dcog.with_(seed=seed))
        spent = {k: 0.0 for k in times}
        for cand in res.candidates:
            out = {}
            for name, ecfg in (("every grasp", every), ("passing grasps only", cfg.evaluation)):
                t0 = time.perf_counter()
                out[name] = evaluate_grasp(cand.vertices, asset.faces, mesh.vertices, mesh.faces, config=ecfg)
                spent[name] += time.perf_counter() - t0
            agree += out["every grasp"].strict_success == out["passing grasps only"].strict_success
            failed += not out["every grasp"].success
            total += 1
        for k in times:
            times[k].append(spent[k])
        print(oid, {k: round(v, 2) for k, v in spent.items()}, flush=True)
    a, b = (np.median(times[k]) for k in times)
    print(
        f"evaluation s per attempt (median of {args.attempts}): every grasp {a:.2f}, passing only {b:.2f}, "
        f"ratio {b / a:.2f}; {failed}/{total} grasps failed the protocol; strict success agrees on {agree}/{total}"
    )


if __name__ == "__main__":
    main()
