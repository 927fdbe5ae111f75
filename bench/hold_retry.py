"""Would the second map also help where the first answer is natural but unlikely to hold?

The shipped single-map default draws a second map only where the first map's grasps have no
natural answer (:func:`model.ranking.wants_second_map`). Most of what still fails is natural and
does not hold. This script grasps maps 0 and 1 of every case (the seeds ``n_samples=2`` would
use), records each answer's hold-head probability (p of six-direction strict success, read on the
cloud as the pipeline reads it), its verdict on the cloud, and its figures on the mesh (protocol,
six-direction hold, force closure, the verdict), so that policies can be compared on the same
grasps afterwards:

- ``shipped``: the second map where the first answer is not natural; it answers if natural;
- ``hold<τ``: also the second map where the first answer's p is below τ; among the two, a natural
  answer first, then the higher p.

τ is chosen on the development list and checked on the test split. Each case is written to
``OUT/cases/<n>.json`` as it finishes, so a stopped run goes on where it was.

    python bench/hold_retry.py --cases bench/results/real_objects_v1/dev/dev_cases.json --out /tmp/hr
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

MEASURES = ("success", "strict", "closure", "natural")
THRESHOLDS = (0.3, 0.4, 0.5, 0.6, 0.7)


def _answer(pts: np.ndarray, mesh, cfg, sample: int) -> dict:
    """Map ``sample``'s answer as the shipped default gives it -> its figures on the mesh, its
    verdict on the cloud, its hold-head probability and the run's seconds."""
    import time

    from model.benchmark import _STATE
    from model.contact.proposer import propose_contacts
    from model.evaluation.metrics import evaluate_grasp
    from model.evaluation.naturalness import naturalness_from_mano
    from model.pipeline import weights_for_map
    from model.ranking import classifier_probabilities

    pipe, asset = _STATE["pipeline"], _STATE["asset"]
    t0 = time.perf_counter()
    labels = propose_contacts(pts - pts.mean(0), seed=cfg.seed + sample)
    fw, _ = weights_for_map(labels, cfg.dcog.finger_weights)
    dcfg = cfg.dcog.with_(seed=cfg.dcog.seed + sample, finger_weights=fw)
    res = pipe.run(pts, config=dcfg, contact_map=labels, answer="hold")
    seconds = time.perf_counter() - t0
    best = res.best
    p_hold = float(classifier_probabilities(pipe.judge(False), pts, [res], cfg.seed, "hold")[0])
    m = evaluate_grasp(best.vertices, asset.faces, mesh.vertices, mesh.faces, config=cfg.evaluation).as_dict()
    nat = naturalness_from_mano(best.mano, asset, mesh.vertices, mesh.faces, regions=pipe.regions)
    return {
        "success": bool(m["success"]),
        "strict": bool(m["strict_success"]),
        "closure": bool(m["force_closure"]),
        "natural": bool(nat.natural),
        "reasons": list(nat.reasons),
        "depth_cm": float(m["depth_cm"]),
        "cloud_natural": bool(res.answer_natural),
        "p_hold": p_hold,
        "penetrating_points": int(best.penetrating_points),
        "e_pen": float(best.energies["pen"]),
        "seconds": seconds,
    }


def judge_case(object_id: str, case_seed: int, cfg) -> dict:
    from model.benchmark import BenchmarkCase, case_view

    mesh, pts, _, _ = case_view(BenchmarkCase(object_id, case_seed), cfg, "full")
    return {"first": _answer(pts, mesh, cfg, 0), "second": _answer(pts, mesh, cfg, 1)}


def choose(case: dict, policy: str) -> tuple[dict, bool]:
    """The policy's answer for a case -> (its record, whether the second map was drawn)."""
    a, b = case["first"], case["second"]
    if policy == "shipped":
        if a["cloud_natural"]:
            return a, False
        return (b if b["cloud_natural"] else a), True
    tau = float(policy.removeprefix("hold<"))
    if a["cloud_natural"] and a["p_hold"] >= tau:
        return a, False
    key = lambda r: (r["cloud_natural"], r["p_hold"])  # noqa: E731
    return (b if key(b) > key(a) else a), True


def summarize(cases: list[dict]) -> dict:
    from model.evaluation.summary import paired_difference, wilson_interval

    out: dict = {"cases": len(cases)}
    base = [choose(c, "shipped")[0] for c in cases]
    for policy in ("first", "shipped", *(f"hold<{t}" for t in THRESHOLDS)):
        picks = [(c["first"], False) if policy == "first" else choose(c, policy) for c in cases]
        row: dict = {"second_maps": sum(drawn for _, drawn in picks)}
        for k in MEASURES:
            flags = [bool(r[k]) for r, _ in picks]
            row[k] = (100 * float(np.mean(flags)), [100 * x for x in wilson_interval(sum(flags), len(flags))])
            d, (lo, hi) = paired_difference(flags, [bool(r[k]) for r in base])
            row[f"{k}_vs_shipped"] = (100 * d, [100 * lo, 100 * hi])
        row["deeper_than_1cm"] = sum(r["depth_cm"] > 1.0 for r, _ in picks)
        out[policy] = row
    # How well the hold head's p separates the first answers that hold from those that don't.
    p = np.array([c["first"]["p_hold"] for c in cases])
    y = np.array([c["first"]["strict"] for c in cases])
    if 0 < y.sum() < len(y):
        from model.classifier.train import roc_auc

        out["first_p_hold_auc"] = float(roc_auc(p, y))
    return out


def main() -> None:
    from case_runs import judged_cases

    def record(oid: str, seed: int, cfg) -> dict:
        return {"object_id": oid, "seed": seed, **judge_case(oid, seed, cfg)}

    args, done = judged_cases(__doc__.splitlines()[0], record)
    summary = {"seed": args.seed, **summarize(done)}
    (Path(args.out) / "summary.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
