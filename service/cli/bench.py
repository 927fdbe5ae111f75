"""``graingrasp bench grasp``: the DCoG benchmark on the held-out split."""

from __future__ import annotations

import argparse
import time
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="benchmarks")
    bsub = p.add_subparsers(dest="bench_command", required=True)
    g = bsub.add_parser("grasp", help="DCoG on the held-out objects: Table 1 and the Table 2 ablation")
    g.add_argument(
        "--limit",
        type=int,
        default=None,
        help="use only the first N cases (default: all of the committed list, model/benchmark_cases.json)",
    )
    g.add_argument("--cases", default=None, help="a case list JSON (default: the committed unbiased list)")
    g.add_argument("--out", required=True, help="output directory")
    g.add_argument(
        "--variants",
        default=None,
        help="comma-separated variants (default: the paper's rows and "
        "ablations; the best-of-n rows ('complete best-of-4', '... by E_pen', '... by hold') and "
        "'geometric w/o E_dc' by name)",
    )
    g.add_argument("--iterations", type=int, default=300)
    g.add_argument("--directions", type=int, default=6)
    g.add_argument("--points", type=int, default=3000)
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--workers", type=int, default=1, help="processes (each runs whole objects)")
    g.add_argument("--threads", type=int, default=None, help="torch threads each (default: free cores / workers)")
    g.add_argument("--model", default="builtin", help="hand model")
    g.add_argument(
        "--heldout",
        default=None,
        help="a `graingrasp data make --split test` run: cases are its posed objects with kept grasps, "
        "whose maps feed 'only opt.' (a selection by the geometric proposer's success: for comparisons with "
        "old reports only)",
    )
    g.add_argument("--cvae", default="shipped", help="CVAE weights: 'shipped', a path, or 'none'")
    g.add_argument("--classifier", default="shipped", help="classifier weights: 'shipped', a path, or 'none'")
    g.add_argument(
        "--view-classifier",
        default="shipped",
        help="classifier weights for one-sided views with a camera: 'shipped' (if any), a path, or 'none' "
        "(the classifier's)",
    )
    g.add_argument(
        "--completion",
        default="shipped",
        help="the guess of a camera view's unseen back: 'shipped' (if any), a path, or 'none' (the rim sphere)",
    )
    g.add_argument("--net-every", type=int, default=None, help="E_net every k iterations (default: DCoG's)")
    g.add_argument(
        "--shape-prior",
        nargs="?",
        const="rays",
        default=None,
        choices=("off", "rays"),
        help="with a camera, a sphere, cylinder or box fitted to the view stands in for its back where one explains "
        "it: the rays' exits from it ('rays', the default of a bare flag); 'off': the completion alone (default: "
        "the pipeline's)",
    )
    g.add_argument("--pictures", type=int, default=6)
    g.set_defaults(func=cmd_bench_grasp)
    c = bsub.add_parser("cases", help="regenerate the committed benchmark case list (about a minute)")
    c.add_argument("--out", default=None, help="where to write it (default: model/benchmark_cases.json)")
    c.add_argument("--blobs", type=int, default=None, help="random blobs, stratified by size (default 12)")
    c.set_defaults(func=cmd_bench_cases)
    sh = bsub.add_parser(
        "sheet",
        help="the contact sheet of a written run: 24 grasps drawn at random, two views each, with their verdicts",
    )
    sh.add_argument("results", help="a run's results.json")
    sh.add_argument("--variant", default="complete", help="which row's grasps (default: complete)")
    sh.add_argument("--out", required=True, help="PNG path")
    sh.add_argument("--seed", type=int, default=0, help="which grasps are drawn (default 0)")
    sh.set_defaults(func=cmd_bench_sheet)
    m = bsub.add_parser("maps", help="CVAE contact maps against annotated maps of held-out grasps: Dice and IoU")
    m.add_argument("--data", required=True, help="a data run: a test-split run, or a training run (see --which)")
    m.add_argument(
        "--which",
        choices=["all", "validation"],
        default="all",
        help="all grasps (a test-split run) or only the validation objects of a training run",
    )
    m.add_argument("--weights", default="shipped", help="CVAE weights: 'shipped' or a path")
    m.add_argument("--samples", type=int, default=4, help="prior samples per grasp for best-of-n")
    m.add_argument("--seed", type=int, default=0)
    m.add_argument("--threads", type=int, default=2)
    m.add_argument("--out", required=True, help="JSON path of the scores")
    m.set_defaults(func=cmd_bench_maps)


def cmd_bench_cases(args: argparse.Namespace) -> int:
    import json

    from model.benchmark_cases import CASES_PATH, DEFAULT_BLOBS, build_case_list

    out = Path(args.out) if args.out else CASES_PATH
    d = build_case_list(args.blobs if args.blobs is not None else DEFAULT_BLOBS)
    out.write_text(json.dumps(d, indent=1) + "\n")
    print(f"{len(d['cases'])} cases ({d['name']}) -> {out}")
    return 0


def cmd_bench_sheet(args: argparse.Namespace) -> int:
    from model.benchmark_sheet import sheet_from_results

    out, nats = sheet_from_results(args.results, args.variant, args.out, args.seed)
    natural = sum(bool(n["natural"]) for n in nats)
    print(f"{out}: {natural} of {len(nats)} '{args.variant}' grasps natural")
    return 0


def cmd_bench_maps(args: argparse.Namespace) -> int:
    import json

    import torch

    from model.cvae.evaluate import CONTACT, score_map_files
    from model.cvae.train import CVAETrainConfig
    from model.cvae.weights import load_weights
    from model.data.splits import grasp_files, split_by_object
    from model.weights import resolve_weights

    torch.set_num_threads(args.threads)
    model = load_weights(resolve_weights(args.weights, "cvae"))
    files = grasp_files(args.data)
    if args.which == "validation":
        files = split_by_object(files, CVAETrainConfig.val_fraction)[1]
    scores = score_map_files(model, files, args.samples, args.seed)
    scores.update(data=str(args.data), which=args.which, weights=str(args.weights))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(scores, indent=1))
    n = args.samples
    print(f"{scores['grasps']} grasps; Dice / IoU per class")
    print(f"{'class':>8} | {'prior':>13} | {'best of ' + str(n):>13} | {'reconstruction':>14}")
    for c in ("none", *CONTACT):
        row = [scores[k][c] for k in ("prior", f"best_of_{n}", "reconstruction")]
        print(f"{c:>8} | " + " | ".join(f"{r['dice']:.3f} / {r['iou']:.3f}" for r in row))
    print(f"wrote {args.out}")
    return 0


def cmd_bench_grasp(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from model.benchmark import (
        DEFAULT_VARIANTS,
        VARIANTS,
        BenchmarkCase,
        BenchmarkConfig,
        cases_from_heldout,
        run_benchmark,
    )
    from model.benchmark_cases import CASES_PATH, load_case_list
    from model.benchmark_report import write_outputs
    from model.compute import DCOG_THREADS, free_threads
    from model.data.engine import read_log
    from model.dcog.config import DCoGConfig

    def weights(spec: str) -> str | None:
        return None if spec == "none" else spec

    cvae = weights(args.cvae)
    if args.variants is not None:
        variants = tuple(v.strip() for v in args.variants.split(","))
    else:
        variants = tuple(v for v in DEFAULT_VARIANTS if cvae or VARIANTS[v].source != "cvae")
    threads = args.threads or free_threads(args.workers, most=DCOG_THREADS)
    dcog = DCoGConfig(iterations=args.iterations, directions=args.directions, seed=args.seed)
    if args.net_every:
        dcog = dcog.with_(net_every=args.net_every)
    cfg = BenchmarkConfig(
        limit=args.limit or 0,
        variants=variants,
        points=args.points,
        seed=args.seed,
        workers=args.workers,
        threads=threads,
        hand_model=args.model,
        dcog=dcog,
        cvae_weights=cvae,
        classifier_weights=weights(args.classifier),
        view_classifier_weights=weights(args.view_classifier),
        completion_weights=weights(args.completion),
        **({} if args.shape_prior is None else {"shape_prior": args.shape_prior}),
        pictures=args.pictures,
    )
    notes: list[str] = []
    if args.heldout:
        all_cases = cases_from_heldout(args.heldout)
        cases = all_cases[: args.limit]
        n_attempts = len(read_log(Path(args.heldout)))
        notes.append(
            f"Cases: {len(all_cases)} of {n_attempts} held-out attempts (test-split objects scaled and posed at random "
            f"by the data engine) had a grasp that passed the protocol; the first {len(cases)} are used."
        )
    else:
        listed = load_case_list(args.cases or CASES_PATH)
        cases = [BenchmarkCase(oid, seed) for oid, seed in listed][: args.limit]
        notes.append(
            f"Cases: {len(cases)} of the {len(listed)} in {Path(args.cases or CASES_PATH).name}, a fixed list of "
            "held-out objects (one of each family of the real-object test split at real size, every named object "
            "and primitive, blobs at evenly spaced size ranks), each posed once (built-in shapes also scaled) from "
            "its own seed; no method's success chose them. 'only opt.' uses the map annotated from the geometric "
            "row's grasp on the same cloud, whatever that grasp's outcome."
        )
    t0 = time.perf_counter()
    with tqdm(total=len(cases), desc="cases", unit="case") as bar:
        records = run_benchmark(cases, cfg, progress=lambda k, n: bar.update(1))
    table = write_outputs(records, cfg, Path(args.out), len(cases), time.perf_counter() - t0, notes)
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
