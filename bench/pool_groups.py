"""Several ``graingrasp bench grasp`` runs (one per benchmark seed) pooled into one grouped report.

Each run's cases are the same list under another seed, so a case key gets its run's seed appended
and the pooled records go through the benchmark's own tables: per group (real objects, their
large-or-thin subset, shapes, blobs, all), every row's rates with Wilson intervals and naturalness,
and its paired difference from the reference row with Newcombe's interval.

    python bench/pool_groups.py RUN_S0 RUN_S1 RUN_S2 --out bench/results/NAME/pooled.md \
        [--variants "complete,geometric maps"] [--reference "geometric maps"]

A run given as ``PATH=LABEL`` has " (LABEL)" added to its rows' names, so that runs of two
versions of the code on the same seeds pool side by side (``--reference "complete (before)"``).

Runs without naturalness in their records (written before it was measured) get it from their
MANO parameters (about 0.2 s a grasp).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import fields
from pathlib import Path

import numpy as np

from model.benchmark import BenchmarkConfig, GraspRecord
from model.benchmark_report import REFERENCE_VARIANT, group_tables, report_markdown


def pooled_records(runs: list[str], variants: list[str] | None) -> list[GraspRecord]:
    """Every record of the runs (of ``variants`` when given), case keys suffixed with their run's seed."""
    from model.benchmark_sheet import case_mesh
    from model.dcog.generate import ManoParams
    from model.evaluation.naturalness import naturalness_from_mano
    from model.hand.asset import load_hand_asset

    names = {f.name for f in fields(GraspRecord)}
    out = []
    for spec in runs:
        run, _, label = spec.partition("=")
        data = json.loads((Path(run) / "results.json").read_text())
        asset = load_hand_asset(data["config"]["hand_model"])
        seed = data["config"]["seed"]
        for r in data["records"]:
            if variants and r["variant"] not in variants:
                continue
            r = {k: v for k, v in r.items() if k in names}
            if not r.get("naturalness") and r.get("mano"):
                mesh = case_mesh(r["object_id"], r["seed"])
                mano = ManoParams(**{k: np.asarray(v) for k, v in r["mano"].items()})
                r["naturalness"] = naturalness_from_mano(mano, asset, mesh.vertices, mesh.faces).as_dict()
            r["case"] = f"{r['case']}#s{seed}"
            if label:
                r["variant"] = f"{r['variant']} ({label})"
            out.append(GraspRecord(**r))
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("runs", nargs="+", help="run folders, one per benchmark seed")
    ap.add_argument("--out", required=True, help="the pooled report (markdown); a .json of the tables beside it")
    ap.add_argument("--variants", default=None, help="comma-separated rows to keep (default: all)")
    ap.add_argument("--reference", default=REFERENCE_VARIANT, help="the row others are paired against")
    args = ap.parse_args()
    variants = args.variants.split(",") if args.variants else None
    records = pooled_records(args.runs, variants)
    groups = group_tables(records, reference=args.reference)
    everything = groups[next(k for k in groups if k.startswith("all cases"))]
    cases = len({r.case for r in records})
    note = f"Pooled over {len(args.runs)} runs (benchmark seeds): {', '.join(args.runs)}."
    c = json.loads((Path(args.runs[0].partition("=")[0]) / "results.json").read_text())["config"]
    keep = ("points", "workers", "threads", "hand_model", "cvae_weights", "classifier_weights")
    cfg = BenchmarkConfig(variants=(), **{k: c[k] for k in keep})
    text = report_markdown(everything, cfg, cases, [note], groups)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    out.with_suffix(".json").write_text(json.dumps(groups, indent=1, default=float))
    print(text)


if __name__ == "__main__":
    main()
