"""The ``graingrasp`` command line: one entry point, one subcommand module per topic."""

from __future__ import annotations

import argparse
import sys

from model.errors import GrainGraspError

from . import bench, data, evaluate, grasp, hand, health, serve, train, worker


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="graingrasp", description="GrainGrasp: dexterous grasps for point clouds")
    sub = ap.add_subparsers(dest="command", required=True)
    hand.register(sub)
    grasp.register(sub)
    evaluate.register(sub)
    bench.register(sub)
    data.register(sub)
    train.register(sub)
    serve.register(sub)
    worker.register(sub)
    health.register(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except GrainGraspError as exc:
        print(f"graingrasp: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
