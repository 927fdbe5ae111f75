"""``graingrasp grasp``: DCoG in this process on a mesh or a cloud, writing result.json."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from model.errors import InputError

from ..settings import Settings


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("grasp", help="generate a grasp for an object mesh or .npy cloud")
    p.add_argument("input", help="mesh (.obj .ply .stl .glb, sampled to --points) or .npy (N, 3) cloud")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--contact-map", help=".npy of N labels (0 none, 1 thumb .. 5 pinky): optimization only")
    src.add_argument(
        "--maps", choices=["cvae", "geometric"], default="cvae",
        help="where the contact map comes from: the CVAE (default; shipped weights) or the geometric proposer",
    )  # fmt: skip
    p.add_argument("--cvae", default="shipped", help="CVAE weights: 'shipped' or a path")
    p.add_argument("--classifier", default="shipped", help="classifier weights for E_net: 'shipped', a path, or 'none'")
    p.add_argument("--finger-weights", default="1,1,1,1,1", help="T,I,M,R,P weights on E_dis (0 drops a finger)")
    p.add_argument("--directions", type=int, default=6)
    p.add_argument("--iterations", type=int, default=300)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--units", choices=["m", "cm", "mm"], default="m", help="units of the input")
    p.add_argument("--points", type=int, default=3000, help="surface samples taken from a mesh")
    p.add_argument("--model", default=None, help="hand model: 'builtin' or a MANO_RIGHT.pkl path")
    p.add_argument("--out", required=True, help="result JSON path")
    p.add_argument("--hand-obj", default=None, help="also write the chosen hand as an OBJ (input units)")
    p.set_defaults(func=cmd_grasp)


def parse_finger_weights(text: str) -> tuple[float, float, float, float, float]:
    try:
        vals = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise InputError(
            f"--finger-weights must be 5 comma-separated numbers, got {text!r}", "finger_weights"
        ) from None
    if len(vals) != 5:
        raise InputError(f"--finger-weights needs 5 values (T,I,M,R,P), got {len(vals)}", "finger_weights")
    return vals  # type: ignore[return-value]


def result_to_json(result, elapsed_s: float | None = None) -> dict:
    """The JSON form of a GraspResult (shared with the service's responses)."""
    best = result.best
    return {
        "hand_model": result.hand_model,
        "units": result.units,
        "mano": best.mano.to_dict(),
        "mano_units": "m",
        "contact_map": {"labels": result.contact_map.astype(int).tolist(), "source": result.contact_source},
        "candidates": [
            {
                "rank": c.rank,
                "direction": c.direction,
                "mano": c.mano.to_dict(),
                "energies": c.energies,
                "penetrating_points": c.penetrating_points,
                "tip_distance_mm": c.tip_distance_mm,
            }
            for c in result.candidates
        ],
        "timings": dict(result.timings, **({"wall_s": elapsed_s} if elapsed_s is not None else {})),
        "notes": list(result.notes),
    }


def cmd_grasp(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from model.classifier.train import load_weights as load_classifier
    from model.cvae.train import load_weights as load_cvae
    from model.dcog.config import DCoGConfig
    from model.io.cloud import load_cloud_file, load_labels
    from model.pipeline import GraspPipeline
    from model.weights import resolve_weights

    from ..hand_models import cached_hand_asset

    t0 = time.perf_counter()
    settings = Settings()
    points, _ = load_cloud_file(args.input, n=args.points, seed=args.seed)
    labels = None
    if args.contact_map:
        labels = load_labels(Path(args.contact_map).read_bytes())
    config = DCoGConfig(
        iterations=args.iterations,
        directions=args.directions,
        seed=args.seed,
        finger_weights=parse_finger_weights(args.finger_weights),
    )
    asset = cached_hand_asset(args.model or settings.mano_model)
    cvae_path = resolve_weights(args.cvae, "cvae") if args.maps == "cvae" and labels is None else None
    cvae = None if cvae_path is None else load_cvae(cvae_path, settings.device)
    clf_path = resolve_weights(args.classifier, "classifier")
    clf = None if clf_path is None else load_classifier(clf_path, settings.device)
    pipe = GraspPipeline(asset, cvae, clf, device=settings.device)
    bars: list = []

    def progress(i: int, n: int) -> None:
        # Opened on the first step, so that input errors print alone.
        if not bars:
            bars.append(tqdm(total=n, desc="DCoG", unit="it", leave=False))
        bars[0].update(1)

    try:
        result = pipe.grasp(points, args.units, config, contact_map=labels, source=args.maps, progress=progress)
    finally:
        for b in bars:
            b.close()
    out = result_to_json(result, time.perf_counter() - t0)
    Path(args.out).write_text(json.dumps(out, indent=1))
    if args.hand_obj:
        import trimesh

        trimesh.Trimesh(result.best.vertices, asset.faces, process=False).export(args.hand_obj)
    b = result.best
    print(
        f"wrote {args.out}: {len(result.candidates)} candidates, chosen direction {b.direction}, "
        f"E_pen {b.energies['pen']:.3g}, optimize {result.timings['optimize_s']:.1f} s, map {result.contact_source}"
    )
    for note in result.notes:
        print(f"note: {note}")
    return 0
