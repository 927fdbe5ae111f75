"""The benchmark's contact sheet: 24 grasps drawn at random from a run, two views each, with the
naturalness verdict and the protocol's outcome on every tile (:mod:`model.evaluation.sheet`).

``record_sheet`` draws from a run's records in memory; ``sheet_from_results`` from a written
``results.json`` (hands are posed again from their MANO parameters, so any past run that kept
them can be drawn, and its naturalness computed if the run predates it).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .errors import InputError
from .evaluation.sheet import SheetTile, render_sheet, sheet_sample

SHEET_SIZE = 24


def verdict_words(naturalness: dict, metrics: dict) -> tuple[str, bool]:
    """One line for a tile: the verdict (with its first reason) and the protocol's outcome; and
    whether the grasp is both natural and a strict success."""
    if naturalness:
        nat = "natural" if naturalness["natural"] else "not natural: " + (naturalness["reasons"] or ["?"])[0]
    else:
        nat = "naturalness not measured"
    ok = "success" if metrics.get("success") else "failure"
    if metrics.get("strict_success") is not None:
        ok += ", holds 6/6" if metrics["strict_success"] else f", holds {metrics.get('hold_directions') or 0}/6"
    good = bool(naturalness.get("natural")) and bool(metrics.get("strict_success", metrics.get("success")))
    return f"{nat[:70]} | {ok}", good


def _posed_hand(mano: dict, layer):
    import torch

    args = {
        k: torch.as_tensor(np.asarray(mano[k], dtype=np.float32))[None]
        for k in ("global_orient", "hand_pose", "transl")
    }
    args["betas"] = torch.as_tensor(np.asarray(mano["betas"], dtype=np.float32))[None]
    with torch.no_grad():
        return layer(**args).vertices[0].numpy().astype(np.float64)


def case_mesh(object_id: str, seed: int | None):
    """A case's object as the benchmark posed it (:func:`model.benchmark.case_object`)."""
    from .data.engine import posed_object
    from .objects import load_object

    return load_object(object_id) if seed is None else posed_object(object_id, seed, 10)[0]


def record_sheet(
    records: Sequence, variant: str, path: Path, hand_model: str = "builtin", seed: int = 0
) -> Path | None:
    """The sheet of ``SHEET_SIZE`` random records of ``variant`` (GraspRecord, hands in memory)."""
    from .hand.asset import load_hand_asset

    rs = [r for r in records if r.variant == variant and r.hand_vertices is not None]
    if not rs:
        return None
    faces = load_hand_asset(hand_model).faces
    tiles = []
    for i in sheet_sample(SHEET_SIZE, len(rs), seed):
        r = rs[i]
        mesh = case_mesh(r.object_id, r.seed)
        words, good = verdict_words(r.naturalness, r.metrics)
        tiles.append(SheetTile(r.hand_vertices, faces, mesh.vertices, mesh.faces, r.case, words, good))
    return render_sheet(tiles, path, title=f"'{variant}': {len(tiles)} grasps drawn at random of {len(rs)}")


def sheet_from_results(results: str | Path, variant: str, path: str | Path, seed: int = 0) -> tuple[Path, list[dict]]:
    """The sheet of a written run; returns it and, per record of ``variant`` in order, its
    naturalness (read from the file, or computed from its MANO parameters when absent)."""
    import torch

    from .dcog.generate import ManoParams
    from .evaluation.naturalness import naturalness_from_mano
    from .hand.asset import load_hand_asset
    from .hand.layer import HandLayer

    data = json.loads(Path(results).read_text())
    asset = load_hand_asset(data["config"]["hand_model"])
    layer = HandLayer(asset, dtype=torch.float32)
    rs = [r for r in data["records"] if r["variant"] == variant]
    if not rs or not all(r.get("mano") for r in rs):
        raise InputError(f"{results}: no records of {variant!r} with MANO parameters", "variant")
    nats = []
    for r in rs:
        if r.get("naturalness"):
            nats.append(r["naturalness"])
            continue
        mesh = case_mesh(r["object_id"], r["seed"])
        mano = ManoParams(**{k: np.asarray(v) for k, v in r["mano"].items()})
        nats.append(naturalness_from_mano(mano, asset, mesh.vertices, mesh.faces).as_dict())
    tiles = []
    for i in sheet_sample(SHEET_SIZE, len(rs), seed):
        r = rs[i]
        mesh = case_mesh(r["object_id"], r["seed"])
        words, good = verdict_words(nats[i], r["metrics"])
        tiles.append(
            SheetTile(_posed_hand(r["mano"], layer), asset.faces, mesh.vertices, mesh.faces, r["case"], words, good)
        )
    out = render_sheet(tiles, path, title=f"'{variant}': {len(tiles)} grasps drawn at random of {len(rs)}")
    return out, nats
