"""Rows of several ``graingrasp bench grasp`` runs on the same cases, side by side, each compared
with one reference row case by case (Newcombe's paired interval): e.g. the 'complete' row of
each training round against one 'geometric maps' row.

    python bench/compare.py RUN_DIR[:LABEL] ... --reference "geometric maps" --out compare.md

Each run's rows are named "variant [LABEL]" (LABEL defaults to the run folder's name). Runs must
share their cases; a case one run lacks is left out of every paired comparison that needs it.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from model.benchmark import GraspRecord
from model.benchmark_report import summarize_records


def load_rows(spec: str) -> tuple[str, list[GraspRecord], int]:
    path, _, label = spec.partition(":")
    run = Path(path)
    data = json.loads((run / "results.json").read_text())
    label = label or run.name
    recs = [GraspRecord(**{**r, "variant": f"{r['variant']} [{label}]"}) for r in data["records"]]
    return label, recs, int(data["cases"])


def pct(row: dict, key: str) -> str:
    lo, hi = row[f"{key}_ci95"]
    return f"{row[f'{key}_rate'] * 100:.1f} ({lo * 100:.0f}-{hi * 100:.0f})"


def diff(p: list[float]) -> str:
    return f"{p[0] * 100:+.1f} ({p[1] * 100:+.0f} to {p[2] * 100:+.0f})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", help="bench grasp output folders, each optionally :LABEL")
    ap.add_argument(
        "--reference",
        default="geometric maps",
        help="the variant to compare with, or 'VARIANT [LABEL]' where several runs have it",
    )
    ap.add_argument("--out", default=None, help="markdown file (default: print)")
    args = ap.parse_args()
    records, cases = [], set()
    for spec in args.runs:
        _, recs, n = load_rows(spec)
        records += recs
        cases.add(n)
    names = {r.variant for r in records}
    refs = sorted(n for n in names if n == args.reference or n.startswith(args.reference + " ["))
    if len(refs) != 1:
        raise SystemExit(f"need exactly one '{args.reference}' row among the runs, found {refs}")
    table = summarize_records(records, max(cases), reference=refs[0])
    lines = [
        f"Rows over {max(cases)} cases (95 % Wilson intervals), and each minus '{refs[0]}' on the same cases "
        "(points, Newcombe's 95 % paired interval; one that excludes 0 is a difference):",
        "",
        "| row | success % | strict % | force closure % | mean ε | Δ success | Δ strict | Δ force closure |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, row in table.items():
        vs = row.get("vs_reference")
        deltas = [diff(vs[k]) for k in ("success", "strict_success", "force_closure")] if vs else ["-"] * 3
        lines.append(
            f"| {name} | {pct(row, 'success')} | {pct(row, 'strict_success')} | {pct(row, 'force_closure')} "
            f"| {row['mean_epsilon']:.3f} | " + " | ".join(deltas) + " |"
        )
    text = "\n".join(lines) + "\n"
    if args.out:
        Path(args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
