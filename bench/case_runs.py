"""What the per-case bench scripts share: for diversity.py and gallery.py, their common options, a
pipeline of the given or the shipped weights, and the first N committed benchmark cases (so no
method's success chose them); for natural_pick.py, natural_retry.py and hold_retry.py, a resumable
loop that judges every case of a list with the shipped pipeline."""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path

import torch
from tqdm import tqdm

from model.benchmark import BenchmarkCase
from model.benchmark_cases import load_case_list
from model.hand.asset import load_hand_asset
from model.pipeline import GraspPipeline


def add_case_options(ap: argparse.ArgumentParser, cases: int, out: str) -> None:
    ap.add_argument("--cases", type=int, default=cases)
    ap.add_argument("--samples", type=int, default=4)
    ap.add_argument("--iterations", type=int, default=300)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default=out)
    ap.add_argument("--cvae", default=None, help="CVAE weights (default: shipped)")
    ap.add_argument("--classifier", default=None, help="classifier weights (default: shipped)")


def pipeline_and_cases(args: argparse.Namespace) -> tuple[GraspPipeline, list[BenchmarkCase]]:
    """The built-in hand with the chosen weights, and the first ``args.cases`` committed cases."""
    torch.set_num_threads(args.threads)
    pipe = GraspPipeline.from_weights(load_hand_asset("builtin"), args.cvae or "shipped", args.classifier or "shipped")
    return pipe, [BenchmarkCase(oid, seed) for oid, seed in load_case_list()[: args.cases]]


def judged_cases(description: str, judge: Callable[[str, int, object], dict]) -> tuple[argparse.Namespace, list[dict]]:
    """Read --cases (a case list JSON), --out and --seed (the benchmark seed: cloud sampling, maps
    and DCoG), then ``judge(object_id, case_seed, cfg)`` each listed case with the shipped pipeline
    at one thread (``cfg``: its BenchmarkConfig). Each record goes to ``OUT/cases/<n>.json`` as it
    finishes, so a stopped run goes on where it was -> (the options, every case's record)."""
    from model.benchmark import BenchmarkConfig, _init_worker
    from model.dcog.config import DCoGConfig

    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--cases", required=True, help="a case list JSON (model/benchmark_cases.py's format)")
    ap.add_argument("--out", required=True)
    ap.add_argument("--seed", type=int, default=0, help="benchmark seed: cloud sampling, maps and DCoG")
    args = ap.parse_args()
    cfg = BenchmarkConfig(seed=args.seed, threads=1, variants=(), dcog=DCoGConfig(seed=args.seed))
    _init_worker(cfg)
    out = Path(args.out)
    (out / "cases").mkdir(parents=True, exist_ok=True)
    for i, (oid, seed) in enumerate(tqdm(load_case_list(args.cases), desc="cases", unit="case")):
        path = out / "cases" / f"{i:03d}.json"
        if not path.exists():
            path.write_text(json.dumps(judge(oid, seed, cfg)))
    return args, [json.loads(p.read_text()) for p in sorted((out / "cases").glob("*.json"))]


def study_main(doc: str, judge_case: Callable[[str, int, object], dict], summarize: Callable[[list], dict]) -> None:
    """A per-case study's command: every listed case judged (:func:`judged_cases`; ``doc``'s first
    line is its description), then the summary of them all written to ``OUT/summary.json`` and
    printed."""

    def record(oid: str, seed: int, cfg) -> dict:
        return {"object_id": oid, "seed": seed, **judge_case(oid, seed, cfg)}

    args, done = judged_cases(doc.splitlines()[0], record)
    summary = {"seed": args.seed, **summarize(done)}
    (Path(args.out) / "summary.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps(summary, indent=1))
