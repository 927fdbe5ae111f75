"""Training views for the back-depth network, made from the training objects' meshes.

A view is a pure function of (object id, view seed): the object is scaled and posed as a data
engine attempt with that seed is (:func:`model.data.engine.posed_object`) and seen by that
attempt's random camera (:func:`model.data.engine.attempt_view`: half the views with 1-2 mm of
depth noise and 3 % strays), its statistical outliers dropped as the service drops them. The truth
is ray-cast on the mesh: where each seen point's ray leaves the object
(:func:`model.objects.views.exit_distances`); strays and rays that miss carry NaN.

:func:`make_views` writes one small ``.npz`` per view into a folder and skips those present, so
a killed run resumes where it stopped; its data card records the command's settings, from which
every file regenerates.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError

CARD_NAME = "completion_card.json"


@dataclass(frozen=True)
class ViewDataConfig:
    """points: the cloud each view is drawn from (as the service's 3,000); keep: points stored per
    view (inputs and truth); views_per_object; seed: the run's, mixed into every view seed."""

    points: int = 3000
    keep: int = 1024
    views_per_object: int = 3
    seed: int = 0


def view_seed(object_id: str, k: int, seed: int) -> int:
    """A stable seed for view ``k`` of an object (by its id, not its place in a list)."""
    return int.from_bytes(hashlib.sha256(f"{object_id}:{k}:{seed}".encode()).digest()[:4], "little") >> 1


def view_example(object_id: str, seed: int, cfg: ViewDataConfig) -> dict[str, np.ndarray]:
    """-> {"features": (K, N_FEATURES) float32, "thickness": (K,) float32 truth in units of the
    view's RMS radius (NaN: a stray or a ray missing the mesh), "noisy": () bool, "scale": () that
    radius, metres}."""
    from ..data.engine import attempt_view, posed_object
    from ..dcog.inputs import kept_points
    from ..dcog.occlusion import camera_frame
    from ..objects.views import exit_distances
    from .features import view_features

    mesh, _, _, _ = posed_object(object_id, seed, cfg.points)
    v, noisy = attempt_view(mesh, seed, cfg.points)
    kept, _ = kept_points(v.points, "m")
    seen, stray = v.points[kept], v.outliers[kept]
    _, q = camera_frame(seen, v.camera)
    vf = view_features(q)
    pick = np.random.default_rng([seed, 2]).choice(len(seen), size=min(cfg.keep, len(seen)), replace=False)
    far = exit_distances(mesh, v.camera, seen[pick])
    thickness = (far - vf.dist[pick]) / vf.scale
    thickness[stray[pick] | ~np.isfinite(thickness)] = np.nan
    return {
        "features": vf.features[pick],
        "thickness": thickness.astype(np.float32),
        "noisy": np.array(noisy),
        "scale": np.array(vf.scale),
    }


def _file(out: Path, object_id: str, k: int) -> Path:
    return out / "views" / f"{object_id.replace('/', '_')}_{k}.npz"


def _make_one(args: tuple[str, int, ViewDataConfig, str]) -> str:
    import torch

    torch.set_num_threads(1)
    object_id, k, cfg, out = args
    path = _file(Path(out), object_id, k)
    ex = view_example(object_id, view_seed(object_id, k, cfg.seed), cfg)
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, object_id=object_id, k=k, **ex)
    os.replace(tmp, path)
    return object_id


def make_views(
    object_ids: Sequence[str],
    cfg: ViewDataConfig,
    out_dir: str | Path,
    workers: int = 1,
    progress: Callable[[int, int], None] | None = None,
) -> dict:
    """Write every view of ``object_ids`` not yet in ``out_dir``; then write and return the data card."""
    if not object_ids:
        raise InputError("no objects to make views of", "objects")
    out = Path(out_dir)
    (out / "views").mkdir(parents=True, exist_ok=True)
    card_path = out / CARD_NAME
    card = {"config": asdict(cfg), "objects": len(object_ids)}
    if card_path.is_file():
        old = json.loads(card_path.read_text())
        grown = dict(old["config"], views_per_object=cfg.views_per_object)
        if grown != card["config"]:  # more views per object may be added later, nothing else changed
            raise InputError(f"{out} holds views made with {old['config']}, not {card['config']}", "out")
    # Every object's first view before any second one: a run stopped early still covers them all.
    todo = [
        (o, k, cfg, str(out)) for k in range(cfg.views_per_object) for o in object_ids if not _file(out, o, k).exists()
    ]
    total, done = len(object_ids) * cfg.views_per_object, len(object_ids) * cfg.views_per_object - len(todo)
    if workers <= 1:
        for job in todo:
            _make_one(job)
            done += 1
            if progress:
                progress(done, total)
    else:
        with ProcessPoolExecutor(workers) as pool:
            for _ in pool.map(_make_one, todo, chunksize=4):
                done += 1
                if progress:
                    progress(done, total)
    card["views"] = len(list((out / "views").glob("*.npz")))
    card_path.write_text(json.dumps(card, indent=1) + "\n")
    return card


def load_views(out_dir: str | Path) -> list[dict]:
    """Every view of a :func:`make_views` folder: {"object_id", "features", "thickness", "noisy", "scale"}."""
    files = sorted((Path(out_dir) / "views").glob("*.npz"))
    files = [f for f in files if not f.name.endswith(".tmp.npz")]
    if not files:
        raise InputError(f"{out_dir} holds no views: run `graingrasp train completion-data` first", "data")
    out = []
    for f in files:
        with np.load(f, allow_pickle=False) as z:
            out.append(
                {
                    k: (str(z[k]) if k == "object_id" else z[k])
                    for k in ("object_id", "features", "thickness", "noisy", "scale")
                }
            )
    return out
