"""What the per-case bench scripts (diversity.py, gallery.py) share: their common options, a
pipeline of the given or the shipped weights, and the first N committed benchmark cases (so no
method's success chose them)."""

from __future__ import annotations

import argparse

import torch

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
