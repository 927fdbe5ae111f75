"""``graingrasp bench grasp``: the DCoG benchmark on the held-out split."""

from __future__ import annotations

import argparse
import time
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="benchmarks")
    bsub = p.add_subparsers(dest="bench_command", required=True)
    g = bsub.add_parser("grasp", help="DCoG on the held-out objects: Table 1 and the Table 2 ablation")
    g.add_argument("--limit", type=int, default=40, help="how many held-out objects (named and primitives first)")
    g.add_argument("--out", required=True, help="output directory")
    g.add_argument("--variants", default=None, help="comma-separated subset of the variants (default: all)")
    g.add_argument("--iterations", type=int, default=300)
    g.add_argument("--directions", type=int, default=6)
    g.add_argument("--points", type=int, default=3000)
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--workers", type=int, default=1, help="processes (each runs whole objects)")
    g.add_argument("--threads", type=int, default=None, help="torch threads per process (default: 2 / workers)")
    g.add_argument("--model", default="builtin", help="hand model")
    g.set_defaults(func=cmd_bench_grasp)


def cmd_bench_grasp(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from model.dcog.config import DCoGConfig
    from model.evaluation.benchmark import VARIANTS, BenchmarkConfig, benchmark_objects, run_benchmark, write_outputs
    from model.objects import object_ids

    variants = tuple(VARIANTS) if args.variants is None else tuple(v.strip() for v in args.variants.split(","))
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown:
        raise SystemExit(f"unknown variants {unknown}; choose from {list(VARIANTS)}")
    threads = args.threads or max(1, 2 // max(1, args.workers))
    cfg = BenchmarkConfig(
        limit=args.limit, variants=variants, points=args.points, seed=args.seed, workers=args.workers,
        threads=threads, hand_model=args.model,
        dcog=DCoGConfig(iterations=args.iterations, directions=args.directions, seed=args.seed),
    )  # fmt: skip
    ids = benchmark_objects(object_ids("test"), args.limit)
    t0 = time.perf_counter()
    with tqdm(total=len(ids), desc="objects", unit="obj") as bar:
        records = run_benchmark(ids, cfg, progress=lambda k, n: bar.update(1))
    table = write_outputs(records, cfg, Path(args.out), len(ids), time.perf_counter() - t0)
    nan = float("nan")
    for name, row in table.items():
        ok = row["successful"] or {}
        print(
            f"{name:>18}: success {row['success_rate'] * 100:5.1f} %"
            f"  volume {ok.get('volume_cm3', nan):.2f} cm3  depth {ok.get('depth_cm', nan):.2f} cm"
            f"  displacement {ok.get('displacement_cm', nan):.2f} cm  median {row['median_total_s']:.2f} s/object"
        )
    print(f"wrote {args.out}/report.md")
    return 0
