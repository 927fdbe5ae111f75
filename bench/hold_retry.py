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

import numpy as np

MEASURES = ("success", "strict", "closure", "natural")
#: τ of the policies compared; above 1, a second map on every request (best-of-2).
THRESHOLDS = (0.3, 0.4, 0.5, 0.6, 0.7, 0.9, 1.01)


def judge_case(object_id: str, case_seed: int, cfg) -> dict:
    from natural_retry import answer_of

    from model.benchmark import BenchmarkCase, case_view

    mesh, pts, _, _ = case_view(BenchmarkCase(object_id, case_seed), cfg, "full")
    return {"first": answer_of(pts, mesh, cfg, 0), "second": answer_of(pts, mesh, cfg, 1)}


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
    from case_runs import study_main

    study_main(__doc__, judge_case, summarize)


if __name__ == "__main__":
    main()
