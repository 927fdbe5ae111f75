"""The compact form of a data-engine run: its attempt log, from which every grasp file regenerates.

An attempt is a pure function of (object id, attempt seed): the object's scale and pose and its
3,000 surface points replay from the seed (:func:`model.data.engine.posed_object`), the hand
replays from the logged MANO parameters, and the labels are re-annotated from that hand. So the
log (a few KB per attempt, gzip-compressed in git) stands for the whole folder of ``.npz`` files
(tens of KB per grasp). :func:`expand_log` writes the folder back.
"""

from __future__ import annotations

import gzip
import json
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..errors import InputError
from .engine import (
    ANNOTATION_MAX_DISTANCE_M,
    CARD_NAME,
    LOG_NAME,
    attempt_view,
    completed_view,
    map_from_record,
    posed_object,
    read_log,
    save_grasp,
)

COMPACT_LOG = "attempts.jsonl.gz"


def pack_run(run_dir: str | Path, dest_dir: str | Path) -> Path:
    """Copy a run's log (gzip-compressed) and data card into ``dest_dir``; returns the log's path."""
    run, dest = Path(run_dir), Path(dest_dir)
    if not (run / LOG_NAME).is_file():
        raise InputError(f"{run} holds no {LOG_NAME}: not a `graingrasp data make` run", "run_dir")
    dest.mkdir(parents=True, exist_ok=True)
    lines = [json.dumps(r, sort_keys=True) for r in read_log(run)]
    out = dest / COMPACT_LOG
    with gzip.open(out, "wt", compresslevel=9) as f:
        f.write("\n".join(lines) + "\n")
    if (run / CARD_NAME).is_file():
        shutil.copyfile(run / CARD_NAME, dest / CARD_NAME)
    return out


def read_compact(path: str | Path) -> list[dict]:
    p = Path(path)
    if not p.is_file():
        raise InputError(f"compact log not found: {p}", "path")
    with gzip.open(p, "rt") as f:
        return [json.loads(line) for line in f if line.strip()]


def expand_log(
    records: list[dict],
    out_dir: str | Path,
    points: int = 3000,
    hand_model: str = "builtin",
    progress: Callable[[int, int], None] | None = None,
) -> int:
    """Regenerate ``grasps/`` and ``negatives/`` ``.npz`` files (as the engine wrote them) from log records.

    points: the cloud size the run used (its data card's config). Files already present are kept.
    Returns the number of files written.
    """
    import torch

    from ..contact.annotate import annotate_contacts
    from ..contact.proposer import GraspStyle, propose_contacts
    from ..hand.asset import load_hand_asset
    from ..hand.layer import HandLayer
    from ..hand.regions import hand_regions

    asset = load_hand_asset(hand_model)
    layer, tips = HandLayer(asset), hand_regions(asset).tips
    out, written = Path(out_dir), 0
    for i, r in enumerate(records, start=1):
        todo = [c for c in r["candidates"] if not (out / c["file"]).exists()]
        if todo:
            mesh, pts, pose, scale = posed_object(r["object_id"], r["seed"], points)
            camera = None
            if "view" in r:  # one camera's view, grasped with its guessed back: that cloud replays too
                v = attempt_view(mesh, r["seed"], points)[0]
                pts, camera = completed_view(v.points, v.camera), v.camera
            if "map" in r:  # a map no rule remakes (a CVAE draw): the log has its points
                proposal = map_from_record(r["map"]["points"], len(pts))
            else:
                style = GraspStyle(**r["style"]) if r.get("style") else None  # older logs: the plain rule
                proposal = propose_contacts(pts - pts.mean(0), seed=r["seed"], style=style)
        for c in todo:
            mano = {k: np.asarray(v, dtype=np.float32) for k, v in c["mano"].items()}
            with torch.no_grad():
                hand = layer(**{k: torch.from_numpy(v)[None] for k, v in mano.items()}, return_normals=False)
            verts = hand.vertices[0].double().numpy()
            labels = annotate_contacts(pts, verts, tips, max_distance=ANNOTATION_MAX_DISTANCE_M)
            save_grasp(
                out / c["file"],
                points=pts,
                labels=labels,
                proposal=proposal,
                mano=mano,
                rotation=pose.rotation,
                translation=pose.translation,
                scale=scale,
                object_id=r["object_id"],
                hand_model=r.get("hand_model", {}),
                rank=c["rank"],
                candidate=c,
                camera=camera,
            )
            written += 1
        if progress:
            progress(i, len(records))
    return written
