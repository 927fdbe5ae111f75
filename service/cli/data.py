"""``graingrasp data make``: synthetic training grasps on the training split (resumable)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("data", help="training data")
    dsub = p.add_subparsers(dest="data_command", required=True)
    m = dsub.add_parser("make", help="DCoG grasps on training objects, kept when they pass the protocol")
    m.add_argument("--out", required=True, help="output directory (resumes if it holds a previous run)")
    m.add_argument("--objects", type=int, default=200, help="how many objects of the split")
    m.add_argument(
        "--split",
        choices=["train", "test"],
        default="train",
        help="train: training data (split order); test: held-out grasps for the benchmark's 'only opt.' "
        "(the benchmark's object order)",
    )
    m.add_argument(
        "--only",
        default=None,
        metavar="PREFIX",
        help="only the split's objects whose id starts with this, e.g. prim/ (the primitives)",
    )
    m.add_argument(
        "--sources",
        dest="group",
        choices=["builtin", "real", "everything"],
        default="builtin",
        help="which sources: the built-in shapes (default), the real household meshes read from "
        "$GRAINGRASP_REAL_OBJECTS (default ../shared/objects), or both",
    )
    m.add_argument("--attempts-per-object", type=int, default=4)
    m.add_argument("--iterations", type=int, default=300)
    m.add_argument("--directions", type=int, default=6)
    m.add_argument("--points", type=int, default=3000)
    m.add_argument("--seed", type=int, default=0)
    m.add_argument("--workers", type=int, default=2)
    m.add_argument("--threads", type=int, default=None, help="torch threads per worker (default: free cores / workers)")
    m.add_argument("--model", default="builtin")
    m.add_argument(
        "--styles",
        choices=["varied", "plain"],
        default=None,
        help="varied: each attempt's proposal lays the fingers out its own way (opposition axis, thumb place, "
        "wrap, spacing, reach); plain: the proposer's one rule (default: varied for train, plain for test)",
    )
    m.add_argument(
        "--cvae",
        default=None,
        help="self-training: each attempt's map is one draw of these CVAE weights, every finger "
        "(default: the geometric proposer)",
    )
    m.add_argument(
        "--view",
        choices=["whole", "camera"],
        default="whole",
        help="whole: grasp the object's surface cloud; camera: what one random camera sees of it (half "
        "the attempts with depth noise and strays), grasped as the service grasps a view with its camera "
        "(needs --cvae: the run draws its map), judged against the whole mesh",
    )
    m.set_defaults(func=cmd_make)
    k = dsub.add_parser("pack", help="the compact form of a run: its gzip-compressed log and data card")
    k.add_argument("run", help="a `graingrasp data make` output directory")
    k.add_argument("--dest", required=True, help="where attempts.jsonl.gz and data_card.json go")
    k.set_defaults(func=cmd_pack)
    e = dsub.add_parser("expand", help="regenerate a run's grasp files from its compact log")
    e.add_argument("log", help="attempts.jsonl.gz (from `graingrasp data pack`)")
    e.add_argument("--out", required=True, help="output directory (grasps/, negatives/, attempts.jsonl)")
    e.add_argument("--points", type=int, default=3000, help="cloud size of the run (its data card's config)")
    e.set_defaults(func=cmd_expand)
    a = dsub.add_parser("audit-blobs", help="re-check the random blobs' exclusions on their built surfaces (minutes)")
    a.add_argument("numbers", nargs="*", help="blob numbers (NNN); none: all 1000")
    a.set_defaults(func=cmd_audit_blobs)
    o = dsub.add_parser("obman", help="CVAE training examples from ObMan + ShapeNetCore (for users who have them)")
    o.add_argument("--obman", required=True, help="ObMan root (holds train/ val/ test/)")
    o.add_argument("--shapenet", required=True, help="ShapeNetCore.v2 root (holds <class_id>/<sample_id>/models/)")
    o.add_argument("--split", choices=["train", "val", "test"], default="train")
    o.add_argument("--out", required=True, help="output directory (grasps/*.npz; resumes)")
    o.add_argument("--model", required=True, help="the official MANO_RIGHT.pkl (ObMan hands are MANO's 778 vertices)")
    o.add_argument("--limit", type=int, default=None)
    o.add_argument("--points", type=int, default=3000)
    o.add_argument("--seed", type=int, default=0)
    o.set_defaults(func=cmd_obman)


def cmd_audit_blobs(args: argparse.Namespace) -> int:
    """Prints each blob the audit rejects; exits 1 where the audit and EXCLUDED_RANDOM disagree on a
    separate-bodies exclusion (the file scan's reasons are a test's to check)."""
    from model.objects.audit import audit_random_blobs
    from model.objects.pybullet_source import EXCLUDED_RANDOM, RANDOM_COUNT

    numbers = args.numbers or [f"{i:03d}" for i in range(RANDOM_COUNT)]
    found = audit_random_blobs(numbers, progress=True)
    for n, why in sorted(found.items()):
        print(f"{n}: {why}")
    listed = {n for n in numbers if "separate bodies" in EXCLUDED_RANDOM.get(n, "")}
    bodies = {n for n, why in found.items() if "separate bodies" in why}
    if bodies == listed:
        print(f"{len(numbers)} blobs audited; the separate-bodies exclusions agree")
        return 0
    for n in sorted(bodies - listed):
        print(f"{n}: found here, missing from EXCLUDED_RANDOM")
    for n in sorted(listed - bodies):
        print(f"{n}: in EXCLUDED_RANDOM as separate bodies, but the audit finds one body")
    return 1


def cmd_pack(args: argparse.Namespace) -> int:
    from model.data.compact import pack_run

    print(f"wrote {pack_run(args.run, args.dest)}")
    return 0


def cmd_expand(args: argparse.Namespace) -> int:
    import shutil

    from tqdm import tqdm

    from model.data.compact import expand_log, read_compact
    from model.data.engine import CARD_NAME, LOG_NAME

    recs = read_compact(args.log)
    out = Path(args.out)
    with tqdm(total=len(recs), desc="attempts", unit="attempt") as bar:
        n = expand_log(recs, out, points=args.points, progress=lambda i, k: bar.update(1))
    (out / LOG_NAME).write_text("".join(json.dumps(r) + "\n" for r in recs))
    card = Path(args.log).with_name(CARD_NAME)
    if card.is_file():
        shutil.copyfile(card, out / CARD_NAME)
    print(f"wrote {n} grasp files under {out}")
    return 0


def cmd_obman(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from model.data.obman import write_obman_examples
    from model.errors import InputError
    from model.hand.asset import load_hand_asset
    from model.hand.regions import hand_regions

    asset = load_hand_asset(args.model)
    if asset.num_vertices != 778:
        raise InputError(
            f"ObMan hands are MANO meshes of 778 vertices; the hand model {args.model!r} has {asset.num_vertices} "
            "(pass the official MANO_RIGHT.pkl)",
            "model",
        )
    bars: list = []

    def progress(i: int, n: int) -> None:
        if not bars:
            bars.append(tqdm(total=n, desc="ObMan samples", unit="sample"))
        bars[0].update(1)

    report = write_obman_examples(
        args.obman,
        args.shapenet,
        args.split,
        args.out,
        hand_regions(asset).tips,
        limit=args.limit,
        points=args.points,
        seed=args.seed,
        progress=progress,
    )
    for b in bars:
        b.close()
    print(json.dumps({k: v for k, v in report.items() if k != "files"}, indent=1))
    return 0


def cmd_make(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from model.compute import DCOG_THREADS, free_threads
    from model.data.engine import EngineConfig, make_data
    from model.dcog.config import DCoGConfig
    from model.errors import InputError
    from model.objects import object_ids

    cfg = EngineConfig(
        attempts_per_object=args.attempts_per_object,
        points=args.points,
        seed=args.seed,
        workers=args.workers,
        threads=args.threads or free_threads(args.workers, most=DCOG_THREADS),
        hand_model=args.model,
        dcog=DCoGConfig(iterations=args.iterations, directions=args.directions),
        styles=args.styles or ("varied" if args.split == "train" else "plain"),
        proposer="cvae" if args.cvae else "geometric",
        cvae_weights=args.cvae,
        view=args.view,
    )
    if args.split == "train":
        ids = [i for i in object_ids("train", args.group) if args.only is None or i.startswith(args.only)]
        ids = ids[: args.objects]
        if not ids:
            raise InputError(f"no training object's id starts with {args.only!r} (ids look like prim/box_...)", "only")
    else:
        from model.benchmark import benchmark_objects

        ids = benchmark_objects(object_ids("test", args.group), args.objects)
    bars: list = []

    def progress(i: int, n: int) -> None:
        if not bars:
            bars.append(tqdm(total=n, desc="attempts", unit="grasp"))
        bars[0].update(1)

    card = make_data(ids, cfg, Path(args.out), progress=progress)
    for b in bars:
        b.close()
    print(json.dumps({k: card[k] for k in ("objects", "attempts", "kept", "keep_rate", "class_balance")}, indent=1))
    return 0
