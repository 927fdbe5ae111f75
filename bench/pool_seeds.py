"""One row of several ``graingrasp bench grasp`` runs pooled over benchmark seeds, against a reference.

A benchmark seed draws each case's surface sample, its camera and its DCoG seeds anew, so the runs
of seeds 0, 1, 2 on one case list are three times the cases for one decision. Each seed's run of
the reference is paired with the same seed's run of the change, case by case, and the pooled
rates are compared with Newcombe's paired interval (as ``bench/compare.py`` does for one seed).

    python bench/pool_seeds.py --variant "partial view + camera" \
        --reference REF_S0 REF_S1 REF_S2 --change NEW_S0 NEW_S1 NEW_S2 [--change-variant NAME] [--out F] \
        [--cases REGEX] [--not-cases REGEX]

--cases / --not-cases keep the case keys that match / do not match a regular expression (from the
key's start), e.g. ``--cases pb/random_`` for the random blobs alone.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

from model.evaluation.summary import paired_difference, wilson_interval

#: (name, the metrics that must all hold). Force closure counts the contacts of a hand sunk into
#: the object too (docs/evaluation.md), so it is also given together with the paper's success.
MEASURES = (
    ("success", ("success",)),
    ("strict success", ("strict_success",)),
    ("force closure", ("force_closure",)),
    ("success and force closure", ("success", "force_closure")),
)


def outcomes(run: str, variant: str) -> dict[str, tuple[bool, ...]]:
    """case key -> one bool per MEASURES entry for ``variant`` in one run folder."""
    recs = json.loads((Path(run) / "results.json").read_text())["records"]
    out = {
        r["case"]: tuple(all(bool(r["metrics"].get(k)) for k in keys) for _, keys in MEASURES)
        for r in recs
        if r["variant"] == variant
    }
    if not out:
        raise SystemExit(f"{run} has no row {variant!r}")
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--variant", required=True, help="the row to pool")
    ap.add_argument("--change-variant", default=None, help="the change's row, where it is another (default: --variant)")
    ap.add_argument("--reference", nargs="+", required=True, help="run folders, one per seed")
    ap.add_argument("--change", nargs="+", required=True, help="run folders, the same seeds in the same order")
    ap.add_argument("--out", default=None, help="write the table (markdown) here as well")
    ap.add_argument("--cases", default=None, help="only the case keys matching this regular expression")
    ap.add_argument("--not-cases", default=None, help="leave out the case keys matching this regular expression")
    args = ap.parse_args()
    if len(args.reference) != len(args.change):
        raise SystemExit("give one change run per reference run (the same seeds)")
    ref, new = [], []
    for a, b in zip(args.reference, args.change, strict=True):
        ra, rb = outcomes(a, args.variant), outcomes(b, args.change_variant or args.variant)
        for case, o in ra.items():
            if args.cases and not re.match(args.cases, case):
                continue
            if args.not_cases and re.match(args.not_cases, case):
                continue
            ref.append(o)
            new.append(rb.get(case, (False,) * len(MEASURES)))  # a case with no grasp is a failure
    n = len(ref)
    lines = [
        f"{n} cases ({len(args.reference)} seeds); rates %, 95 % Wilson intervals; change − reference, "
        "points, Newcombe's paired 95 % interval",
        "",
        "| measure | reference | change | change − reference |",
        "|---|---|---|---|",
    ]
    for j, (name, _) in enumerate(MEASURES):
        a, b = [o[j] for o in ref], [o[j] for o in new]
        (la, ha), (lb, hb) = wilson_interval(sum(a), n), wilson_interval(sum(b), n)
        d, (lo, hi) = paired_difference(b, a)
        lines.append(
            f"| {name} | {100 * sum(a) / n:.1f} ({100 * la:.0f}-{100 * ha:.0f}) | {100 * sum(b) / n:.1f} "
            f"({100 * lb:.0f}-{100 * hb:.0f}) | {100 * d:+.1f} ({100 * lo:+.0f} to {100 * hi:+.0f}) |"
        )
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        Path(args.out).write_text(text)


if __name__ == "__main__":
    main()
