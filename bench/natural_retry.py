"""Does a second contact map help where the first gives no natural grasp?

Without the retry, the whole-cloud default draws one geometric map, runs DCoG, and answers with
the most likely survivor that the naturalness verdict, judged on the cloud, calls natural
(:func:`model.ranking.first_natural`); where none is, the hold head's pick answers. This script
compares that ("first") with the retry that ships (:func:`model.ranking.wants_second_map`): where
the first run has no natural survivor, draw the map of sample 1 (the seed that ``n_samples=2``
would use), run DCoG on it, and answer with its natural survivor if it has one, else keep the
first answer. Both answers are judged on the mesh: the protocol, the six-direction hold, force
closure and the verdict. Paired differences use Newcombe's interval; the retry's cost is the
share of cases that retry.

Each case is written to ``OUT/cases/<n>.json`` as it finishes, so a stopped run goes on where it
was.

    python bench/natural_retry.py --cases bench/results/real_objects_v1/dev/dev_cases.json --out /tmp/nr
"""

from __future__ import annotations

import time

import numpy as np

MEASURES = ("success", "strict", "closure", "natural")


def answer_of(pts: np.ndarray, mesh, cfg, sample: int) -> dict:
    """The default's answer on map ``sample`` -> its figures on the mesh, its verdict on the
    cloud, its hold-head probability (six-direction strict success, read on the cloud as the
    pipeline reads it), its penetration as DCoG saw it, and the run's seconds."""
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
        "p_hold": float(classifier_probabilities(pipe.judge(False), pts, [res], cfg.seed, "hold")[0]),
        "penetrating_points": int(best.penetrating_points),
        "e_pen": float(best.energies["pen"]),
        "seconds": seconds,
    }


def judge_case(object_id: str, case_seed: int, cfg) -> dict:
    from model.benchmark import BenchmarkCase, case_view

    mesh, pts, _, _ = case_view(BenchmarkCase(object_id, case_seed), cfg, "full")
    first = answer_of(pts, mesh, cfg, 0)
    second = None if first["cloud_natural"] else answer_of(pts, mesh, cfg, 1)
    retry = second if second is not None and second["cloud_natural"] else first
    return {"first": first, "second": second, "retry": retry}


def summarize(cases: list[dict]) -> dict:
    from model.evaluation.summary import paired_difference, wilson_interval

    out: dict = {"cases": len(cases), "retried": sum(c["second"] is not None for c in cases)}
    out["switched"] = sum(c["second"] is not None and c["second"]["cloud_natural"] for c in cases)
    for arm in ("first", "retry"):
        row = {}
        for k in MEASURES:
            flags = [bool(c[arm][k]) for c in cases]
            row[k] = (100 * float(np.mean(flags)), [100 * x for x in wilson_interval(sum(flags), len(flags))])
        row["deeper_than_1cm"] = sum(c[arm]["depth_cm"] > 1.0 for c in cases)
        out[arm] = row
    out["retry_minus_first"] = {}
    for k in MEASURES:
        d, (lo, hi) = paired_difference([c["retry"][k] for c in cases], [c["first"][k] for c in cases])
        out["retry_minus_first"][k] = (100 * d, [100 * lo, 100 * hi])
    first_s = [c["first"]["seconds"] for c in cases]
    total_s = [c["first"]["seconds"] + (c["second"]["seconds"] if c["second"] else 0.0) for c in cases]
    out["median_s"] = {"first": float(np.median(first_s)), "retry": float(np.median(total_s))}
    out["mean_s"] = {"first": float(np.mean(first_s)), "retry": float(np.mean(total_s))}
    return out


def main() -> None:
    from case_runs import study_main

    study_main(__doc__, judge_case, summarize)


if __name__ == "__main__":
    main()
