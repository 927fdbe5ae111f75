"""Which of a run's finished candidates to answer with, judged by success and by naturalness.

A DCoG run keeps 3 of its 6 palm directions to the end (successive halving) and the hold head
picks the answer among them. This script runs the shipped default for a whole cloud (geometric
maps, the anatomy prior) on a case list, and judges every finished candidate: the protocol, the
six-direction hold, force closure and the naturalness verdict, plus the hold head's probability.
Its summary then compares ways of picking from the same candidates:

- hold: the hold head's pick (the shipped rule);
- natural, then hold: the most likely among the candidates the verdict calls natural on the
  object's mesh, the hold head's pick where none is;
- cloud-natural, then hold: the same with the verdict judged on the cloud alone, as a live run
  can (:func:`model.ranking.first_natural`);
- opposed, then hold; free, then hold: the same with only thumb opposition, or only
  self-penetration <= 3 mm, as the filter;
- random: the mean over the candidates; any: whether some candidate would do.

Each case's candidates are written to ``OUT/cases/<n>.json`` as they finish, so a run that stops
goes on where it was. Rates over cases with 95 % Wilson intervals, paired differences to "hold"
with Newcombe's interval.

    python bench/natural_pick.py --cases bench/results/real_objects_v1/dev/dev_cases.json --out /tmp/np
"""

from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

RULES = ("hold", "natural, then hold", "cloud-natural, then hold", "opposed, then hold", "free, then hold")


def judge_case(object_id: str, case_seed: int, cfg) -> list[dict]:
    """Every finished candidate of the default run on one case -> its figures."""
    from model.benchmark import _STATE, BenchmarkCase, case_view
    from model.contact.proposer import propose_contacts
    from model.evaluation.metrics import evaluate_grasp
    from model.evaluation.naturalness import naturalness_from_mano
    from model.pipeline import weights_for_map
    from model.ranking import candidate_probabilities, first_natural

    pipe, asset = _STATE["pipeline"], _STATE["asset"]
    mesh, pts, _, _ = case_view(BenchmarkCase(object_id, case_seed), cfg, "full")
    labels = propose_contacts(pts - pts.mean(0), seed=cfg.seed)
    fw, _ = weights_for_map(labels, cfg.dcog.finger_weights)
    res = pipe.run(pts, config=cfg.dcog.with_(finger_weights=fw), contact_map=labels, answer="dcog")
    alive = [c for c in res.candidates if c.pruned_at is None]
    survivors = replace(res, candidates=alive)
    p = candidate_probabilities(pipe.classifier, pts, survivors, cfg.dcog.seed, "hold")
    t0 = time.perf_counter()
    on_cloud = [first_natural(survivors, [i], asset, pipe.regions, pts) is not None for i in range(len(alive))]
    cloud_s = (time.perf_counter() - t0) / len(alive)
    out = []
    for c, prob, cloud_natural in zip(alive, p, on_cloud, strict=True):
        m = evaluate_grasp(c.vertices, asset.faces, mesh.vertices, mesh.faces, config=cfg.evaluation).as_dict()
        nat = naturalness_from_mano(c.mano, asset, mesh.vertices, mesh.faces, regions=pipe.regions)
        out.append(
            {
                "direction": c.direction,
                "hold_p": float(prob),
                "success": bool(m["success"]),
                "strict": bool(m["strict_success"]),
                "closure": bool(m["force_closure"]),
                "natural": bool(nat.natural),
                "cloud_natural": bool(cloud_natural),
                "cloud_verdict_s": cloud_s,
                "fold_mm": float(nat.fold_mm),
                "opposed": bool(nat.thumb_opposed),
                "self_pen_mm": float(nat.self_penetration_mm),
                "reasons": list(nat.reasons),
            }
        )
    return out


def pick(cands: list[dict], rule: str) -> dict:
    order = sorted(cands, key=lambda c: -c["hold_p"])
    if rule == "hold":
        return order[0]
    key = {
        "natural, then hold": lambda c: c["natural"],
        "cloud-natural, then hold": lambda c: c["cloud_natural"],
        "opposed, then hold": lambda c: c["opposed"],
        "free, then hold": lambda c: c["self_pen_mm"] <= 3.0,
    }[rule]
    kept = [c for c in order if key(c)]
    return (kept or order)[0]


def summarize(cases: list[list[dict]]) -> dict:
    from model.evaluation.summary import paired_difference, wilson_interval

    measures = ("success", "strict", "closure", "natural")
    table: dict[str, dict] = {}
    picks = {r: [pick(c, r) for c in cases] for r in RULES}
    for r in RULES:
        row = {}
        for k in measures:
            flags = [bool(p[k]) for p in picks[r]]
            row[k] = (100 * np.mean(flags), [100 * x for x in wilson_interval(sum(flags), len(flags))])
            if r != "hold":
                d, (lo, hi) = paired_difference(flags, [bool(p[k]) for p in picks["hold"]])
                row[k + "_vs_hold"] = (100 * d, [100 * lo, 100 * hi])
        table[r] = row
    table["random"] = {k: (100 * float(np.mean([np.mean([c[k] for c in cs]) for cs in cases])), None) for k in measures}
    table["any"] = {k: (100 * float(np.mean([any(c[k] for c in cs) for cs in cases])), None) for k in measures}
    return {"cases": len(cases), "candidates": int(sum(len(c) for c in cases)), "table": table}


def main() -> None:
    from case_runs import judged_cases

    def record(oid: str, seed: int, cfg) -> dict:
        return {"object_id": oid, "seed": seed, "candidates": judge_case(oid, seed, cfg)}

    args, done = judged_cases(__doc__.splitlines()[0], record)
    summary = summarize([d["candidates"] for d in done if d["candidates"]])
    summary["seed"] = args.seed
    (Path(args.out) / "summary.json").write_text(json.dumps(summary, indent=1))
    for rule, row in summary["table"].items():
        print(rule.ljust(20), "  ".join(f"{k} {v[0]:5.1f}" for k, v in row.items() if v is not None and "_vs" not in k))
        print(
            " " * 20,
            "  ".join(f"{k} {v[0]:+5.1f} ({v[1][0]:+.0f} to {v[1][1]:+.0f})" for k, v in row.items() if "_vs" in k),
        )


if __name__ == "__main__":
    main()
