"""The synthetic grasp data engine: DCoG grasps on training objects, kept when they pass the
evaluation protocol, annotated into per-fingertip contact maps (GrainGrasp Section III-A).

Every attempt is a pure function of (object id, attempt index, base seed): the object is scaled
and posed at random, 3,000 surface points are sampled, the geometric proposer makes a contact map,
DCoG grasps, the protocol judges the grasp, and a kept grasp's map is re-annotated from the hand
itself. One ``.npz`` per grasp (``grasps/`` when kept, ``negatives/`` when it failed: the
classifier's negatives) and one JSON line per attempt go into the output folder, so a
run can stop at any time and resume where it was; a data card sums it up. Only training-split
objects are used.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..dcog.config import DCoGConfig
from ..errors import InputError
from ..evaluation.config import EvaluationConfig
from ..hand.topology import FINGERS
from ..io.weights import file_hash

LOG_NAME = "attempts.jsonl"
PROPOSERS = ("geometric", "cvae")
#: What an attempt's DCoG run sees of its object: "whole", the surface cloud; "camera", what one
#: random camera sees of it (:func:`attempt_view`), grasped as the service grasps a cloud that comes
#: with its camera, and judged against the whole mesh.
VIEWS = ("whole", "camera")
#: With view "camera", the attempts whose camera has 1-2 mm of depth noise and 3 % strays (the
#: benchmark's noisy view); the others see the surface exactly.
NOISY_VIEW_SHARE = 0.5
CARD_NAME = "data_card.json"
#: A fingertip further than this from the object claims no points: fingers off the object leave no labels.
ANNOTATION_MAX_DISTANCE_M = 0.01


@dataclass(frozen=True)
class EngineConfig:
    """attempts_per_object: grasps tried per object; points: samples per cloud; seed: base seed of
        every random choice; dcog / evaluation: the optimizer and the protocol; workers, threads:
        processes and torch threads per process (keep workers × threads <= cores). The evaluation runs
    the six-direction hold test by default, so every candidate's record says whether it holds (a grasp that
    fails the protocol cannot hold, and is not dropped five more times to show it)."""

    attempts_per_object: int = 4
    points: int = 3000
    seed: int = 0
    dcog: DCoGConfig = field(default_factory=DCoGConfig)
    evaluation: EvaluationConfig = field(default_factory=lambda: EvaluationConfig(hold_test=True, hold_failures=False))
    workers: int = 1
    threads: int = 2
    hand_model: str = "builtin"
    #: "varied": each attempt's proposal has its own :class:`~model.contact.proposer.GraspStyle`
    #: (drawn from the attempt's seed); "plain": the proposer's one rule.
    styles: str = "varied"
    #: Where each attempt's contact map comes from: "geometric" (the proposer, with ``styles``) or
    #: "cvae" (a draw of the CVAE at ``cvae_weights``, seeded by the attempt: self-training).
    proposer: str = "geometric"
    cvae_weights: str | None = None
    #: One of :data:`VIEWS`. "camera" takes the CVAE proposer: the map is drawn inside the
    #: pipeline's run on the view with its guessed back, with the shipped classifier's E_net, as the
    #: service does for a cloud that comes with a camera.
    view: str = "whole"

    def __post_init__(self):
        if self.view not in VIEWS:
            raise InputError(f"view must be one of {VIEWS}, got {self.view!r}", "view")
        if self.view == "camera" and self.proposer != "cvae":
            raise InputError("camera views draw their maps with the CVAE: give cvae_weights", "view")
        if self.styles not in ("varied", "plain"):
            raise InputError(f"styles must be 'varied' or 'plain', got {self.styles!r}", "styles")
        if self.proposer not in PROPOSERS:
            raise InputError(f"proposer must be one of {PROPOSERS}, got {self.proposer!r}", "proposer")
        if (self.proposer == "cvae") != (self.cvae_weights is not None):
            raise InputError("the cvae proposer needs cvae_weights, and only it takes them", "cvae_weights")
        if self.cvae_weights is not None and not Path(self.cvae_weights).is_file():
            raise InputError(f"CVAE weights not found: {self.cvae_weights}", "cvae_weights")


def map_record(labels: np.ndarray) -> dict[str, list[int]]:
    """A contact map as the log keeps it: each finger class's point indices ("1".."5"), so a map
    that no rule remakes (a CVAE draw) still regenerates exactly from the log."""
    return {str(c): np.flatnonzero(labels == c).tolist() for c in range(1, 6)}


def map_from_record(rec: dict[str, list[int]], n: int) -> np.ndarray:
    """(n,) int64 classes from :func:`map_record`'s dict."""
    labels = np.zeros(n, dtype=np.int64)
    for c, idx in rec.items():
        labels[np.asarray(idx, dtype=np.int64)] = int(c)
    return labels


def attempt_style(seed: int, styles: str):
    """The proposal style of an attempt with this seed (None: the plain rule)."""
    from ..contact.proposer import random_style

    return random_style(np.random.default_rng([seed, 1])) if styles == "varied" else None


def attempt_key(object_id: str, k: int) -> str:
    return f"{object_id}#{k}"


def attempt_seed(base: int, object_id: str, k: int) -> int:
    """A 31-bit seed from the attempt's identity (stable across runs and machines)."""
    import hashlib

    h = hashlib.sha256(f"{base}:{object_id}:{k}".encode()).digest()
    return int.from_bytes(h[:4], "little") & 0x7FFFFFFF


_STATE: dict = {}


def _init_worker(hand_model: str, threads: int, cvae_weights: str | None = None, view: str = "whole") -> None:
    import torch

    from ..hand.asset import load_hand_asset
    from ..hand.layer import HandLayer
    from ..hand.regions import hand_regions

    torch.set_num_threads(threads)
    asset = load_hand_asset(hand_model)
    _STATE.update(asset=asset, layer=HandLayer(asset), regions=hand_regions(asset), cvae=None)
    if cvae_weights is not None:
        _STATE.update(cvae_hash=file_hash(cvae_weights))
    if view == "camera":  # the pipeline's run draws the map: it holds the CVAE
        from ..pipeline import GraspPipeline

        # The rim-sphere back, as completed_view makes it: the logged runs replay on that cloud.
        pipe = GraspPipeline.from_weights(asset, cvae_weights, "shipped", completion=None, shape_prior="off")
        _STATE.update(pipeline=pipe)
    elif cvae_weights is not None:
        from ..cvae.weights import load_weights

        _STATE.update(cvae=load_weights(cvae_weights))


def attempt_view(mesh, seed: int, points: int):
    """What one random camera sees of an attempt's posed mesh (metres), drawn from the attempt's
    seed: (:class:`~model.objects.views.View`, noisy: whether the camera has depth noise and strays)."""
    from ..objects.views import SENSOR_NOISE_M, SENSOR_STRAY_FRACTION, camera_view

    rng = np.random.default_rng([seed, 1])
    noisy = bool(rng.random() < NOISY_VIEW_SHARE)
    v = camera_view(
        mesh,
        points,
        int(rng.integers(2**31)),
        noise_m=SENSOR_NOISE_M if noisy else (0.0, 0.0),
        outlier_fraction=SENSOR_STRAY_FRACTION if noisy else 0.0,
    )
    return v, noisy


def completed_view(points: np.ndarray, camera: np.ndarray) -> np.ndarray:
    """points: (N, 3) what a camera at camera (3,) saw, metres -> (M, 3) the cloud a camera view's
    run grasps: the points that are not statistical outliers, then their guessed back."""
    from ..dcog.inputs import kept_points
    from ..dcog.scene import Scene

    kept, _ = kept_points(points, "m")
    return Scene.of(camera=camera).completed(np.asarray(points, dtype=np.float64)[kept])[0]


def attempt_map(pts: np.ndarray, seed: int, cfg: EngineConfig):
    """The attempt's contact map (N,) int64 and style: the geometric proposer's (style from the
    seed) or, for self-training, one draw of the worker's CVAE with every finger."""
    if cfg.proposer == "cvae":
        import torch

        cvae = _STATE["cvae"]
        xyz = torch.as_tensor(pts, dtype=next(cvae.parameters()).dtype)
        g = torch.Generator().manual_seed(seed)
        with torch.no_grad():
            return cvae.sample(xyz, 1, generator=g).cpu().numpy()[0].astype(np.int64), None
    from ..contact.proposer import propose_contacts

    style = attempt_style(seed, cfg.styles)
    return propose_contacts(pts - pts.mean(0), seed=seed, style=style), style


def _round(a: np.ndarray, digits: int = 6) -> list[float]:
    return [round(float(x), digits) for x in np.ravel(a)]


def run_attempt(object_id: str, k: int, cfg: EngineConfig, out_dir: Path) -> dict:
    """One attempt: one posed object, one DCoG run, every candidate judged by the protocol.

    Each of DCoG's candidates (one per initial palm direction) is a separate grasp: it is evaluated,
    annotated and written to ``grasps/`` when it succeeds or ``negatives/`` when it fails. The log
    record keeps, per candidate, its MANO parameters and metrics, so the log alone regenerates the
    data (:mod:`model.data.compact`). Returns the record.
    """
    from ..contact.annotate import annotate_contacts
    from ..dcog.generate import generate_grasp
    from ..evaluation.metrics import evaluate_grasp

    t0 = time.perf_counter()
    seed = attempt_seed(cfg.seed, object_id, k)
    mesh, pts, pose, scale = posed_object(object_id, seed, cfg.points)
    view, camera = None, None
    if cfg.view == "camera":
        from ..cloud_options import CloudOptions
        from ..dcog.scene import Scene

        v, noisy = attempt_view(mesh, seed, cfg.points)
        seen = CloudOptions(Scene.of(camera=v.camera))
        res = _STATE["pipeline"].run(
            v.points, config=cfg.dcog.with_(seed=seed), source="cvae", answer="dcog", cloud=seen
        )
        pts, proposal, style, camera = res.cloud, res.cloud_map, None, v.camera
        view = {
            "camera": _round(v.camera),
            "noisy": noisy,
            "visible_fraction": round(v.visible_fraction, 4),
            "points": len(pts),
        }
    else:
        proposal, style = attempt_map(pts, seed, cfg)
        res = generate_grasp(_STATE["layer"], _STATE["regions"], pts, proposal, config=cfg.dcog.with_(seed=seed))
    record: dict = {
        "key": attempt_key(object_id, k),
        "object_id": object_id,
        "attempt": k,
        "seed": seed,
        "scale": scale,
        "style": None if style is None else style.to_dict(),
        "candidates": [],
        "seconds": 0.0,
    }
    if cfg.proposer == "cvae":
        record["map"] = {"source": "cvae", "weights": _STATE["cvae_hash"], "points": map_record(proposal)}
    if view is not None:
        record["view"] = view
    for cand in res.candidates:
        m = evaluate_grasp(cand.vertices, _STATE["asset"].faces, mesh.vertices, mesh.faces, config=cfg.evaluation)
        labels = annotate_contacts(pts, cand.vertices, _STATE["regions"].tips, max_distance=ANNOTATION_MAX_DISTANCE_M)
        c = {
            "rank": cand.rank,
            "direction": cand.direction,
            "success": m.success,
            "volume_cm3": m.volume_cm3,
            "depth_cm": m.depth_cm,
            "displacement_cm": m.displacement_cm,
            "hold_displacements_cm": None if m.hold_displacements_cm is None else _round(m.hold_displacements_cm, 4),
            "hold_directions": m.hold_directions,
            "strict_success": m.strict_success,
            "epsilon": round(m.epsilon, 6),
            "force_closure": m.force_closure,
            "label_counts": np.bincount(labels, minlength=6).tolist(),
            "mano": {name: _round(v) for name, v in cand.mano.to_dict().items()},
        }
        grasp_dir = out_dir / ("grasps" if m.success else "negatives")
        path = grasp_dir / f"{record['key'].replace('/', '_').replace('#', '_')}_r{cand.rank}.npz"
        save_grasp(
            path,
            points=pts,
            labels=labels,
            proposal=proposal,
            mano=cand.mano.to_dict(),
            rotation=pose.rotation,
            translation=pose.translation,
            scale=scale,
            object_id=object_id,
            hand_model=res.hand_model,
            rank=cand.rank,
            candidate=c,
            camera=camera,
        )
        c["file"] = str(path.relative_to(out_dir))
        record["candidates"].append(c)
    record["hand_model"] = res.hand_model
    record["seconds"] = time.perf_counter() - t0
    return record


def save_grasp(
    path: Path,
    *,
    points: np.ndarray,
    labels: np.ndarray,
    proposal: np.ndarray,
    mano: dict,
    rotation: np.ndarray,
    translation: np.ndarray,
    scale: float,
    object_id: str,
    hand_model: dict,
    rank: int,
    candidate: dict,
    camera: np.ndarray | None = None,
) -> None:
    """Write one judged grasp's ``.npz`` atomically (a killed run leaves no half-written grasp).

    points: (N, 3) metres, the posed cloud; labels / proposal: (N,) classes 0..5; mano: the MANO
    parameters; candidate: its log entry, whose protocol figures go in too. strict_success is -1
    where the run had no hold test. camera: (3,) metres, for an attempt that saw one camera's view
    (points is then that view with its guessed back), else None.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    strict = candidate.get("strict_success")
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(
        tmp,
        points=points.astype(np.float32),
        labels=labels.astype(np.uint8),
        proposal=proposal.astype(np.uint8),
        **{k: np.asarray(v, dtype=np.float32) for k, v in mano.items()},
        rotation=rotation,
        translation=translation,
        scale=scale,
        object_id=np.array(object_id),
        hand_model=np.array(json.dumps(hand_model)),
        rank=rank,
        success=np.array(candidate["success"]),
        volume_cm3=candidate["volume_cm3"],
        displacement_cm=candidate["displacement_cm"],
        strict_success=np.int8(-1 if strict is None else int(strict)),
        **({} if camera is None else {"camera": np.asarray(camera, dtype=np.float64)}),
    )
    tmp.replace(path)


def posed_object(object_id: str, seed: int, points: int):
    """The attempt's object: scaled and posed at random, and its surface cloud, all from ``seed``.

    Real objects (``real/...``) keep their real size: the scale is drawn, to keep the streams of
    every source alike, and is 1.

    Returns (mesh (trimesh, metres, posed), points (N, 3) float64 metres, pose, scale).
    """
    from ..objects import get_spec, load_object, random_pose, random_scale, sample_surface

    rng = np.random.default_rng(seed)
    mesh = load_object(object_id).copy()
    scale = random_scale(rng)
    if get_spec(object_id).source == "real":
        scale = 1.0
    pose = random_pose(rng)
    mesh.apply_scale(scale)
    mesh.apply_transform(np.vstack([np.c_[pose.rotation, pose.translation], [0, 0, 0, 1]]))
    pts = sample_surface(mesh, points, rng).points.astype(np.float64)
    return mesh, pts, pose, scale


def _run_job(args: tuple[str, int, EngineConfig, str]) -> dict:
    object_id, k, cfg, out = args
    return run_attempt(object_id, k, cfg, Path(out))


def done_keys(out_dir: Path) -> set[str]:
    """Attempts already logged; a line cut short by a killed run does not count, so it runs again."""
    return {r["key"] for r in read_log(out_dir) if "key" in r}


def make_data(
    object_ids: Sequence[str], cfg: EngineConfig, out_dir: Path, progress: Callable[[int, int], None] | None = None
) -> dict:
    """Run every attempt not yet in the log, appending to it; then write and return the data card."""
    out_dir.mkdir(parents=True, exist_ok=True)
    done = done_keys(out_dir)
    jobs = [
        (oid, k, cfg, str(out_dir))
        for k in range(cfg.attempts_per_object)  # attempt-major: a run cut short still covers every object
        for oid in object_ids
        if attempt_key(oid, k) not in done
    ]
    t0 = time.perf_counter()
    with open(out_dir / LOG_NAME, "a") as log:

        def record(r: dict, i: int) -> None:
            log.write(json.dumps(r) + "\n")
            log.flush()
            if progress:
                progress(i, len(jobs))

        if cfg.workers <= 1:
            _init_worker(cfg.hand_model, cfg.threads, cfg.cvae_weights, cfg.view)
            for i, job in enumerate(jobs, start=1):
                record(_run_job(job), i)
        else:
            import multiprocessing as mp

            ctx = mp.get_context("spawn")
            init = (cfg.hand_model, cfg.threads, cfg.cvae_weights, cfg.view)
            with ctx.Pool(cfg.workers, initializer=_init_worker, initargs=init) as pool:
                for i, r in enumerate(pool.imap_unordered(_run_job, jobs), start=1):
                    record(r, i)
    return write_card(out_dir, cfg, time.perf_counter() - t0)


def read_log(out_dir: Path) -> list[dict]:
    """The attempt records of a run (lines cut short by a killed run are skipped)."""
    log = out_dir / LOG_NAME
    recs = []
    for line in log.read_text().splitlines() if log.exists() else []:
        try:
            recs.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return recs


def hold_labels(data_dir) -> dict[str, int]:
    """Hold labels of the grasp files of one data-engine run or several (see
    :func:`~model.data.splits.data_dirs`), from their attempt logs: a grasp's six-direction strict
    success (penetration under the protocol's bound and all six directions hold), absolute file
    path -> 1 / 0 (-1 where the run had no hold test)."""
    from .splits import data_dirs

    def label(c: dict) -> int:
        strict = c.get("strict_success")
        return -1 if strict is None else int(bool(strict))

    runs = [(d, c) for d in data_dirs(data_dir) for r in read_log(d) for c in r.get("candidates", [])]
    return {str((d / c["file"]).resolve()): label(c) for d, c in runs if "file" in c}


def grasp_hold_label(z, path: Path, holds: dict[str, int] | None) -> int:
    """A grasp file's hold label, 1 / 0 / -1 (unknown): the open ``.npz`` ``z``'s own where it
    carries one; otherwise (older files) ``holds``, the :func:`hold_labels` of its run."""
    if "strict_success" in z.files:
        return int(z["strict_success"])
    return -1 if holds is None else holds.get(str(Path(path).resolve()), -1)


def _mean_of(cands: list[dict], key: str) -> float | None:
    vals = [c[key] for c in cands if c.get(key) is not None]
    return float(np.mean(vals)) if vals else None


def write_card(out_dir: Path, cfg: EngineConfig, session_s: float = 0.0) -> dict:
    """The data card: objects, attempts, grasps judged and kept, class balance and time, from the log."""
    recs = read_log(out_dir)
    cands = [c for r in recs for c in r["candidates"]]
    kept = [c for c in cands if c["success"]]
    counts = np.sum([c["label_counts"] for c in kept], axis=0).tolist() if kept else [0] * 6
    total = max(1, sum(counts))
    fingers = FINGERS
    card = {
        "objects": len({r["object_id"] for r in recs}),
        "objects_with_kept_grasps": len({r["object_id"] for r in recs if any(c["success"] for c in r["candidates"])}),
        "attempts": len(recs),
        "grasps_judged": len(cands),
        "kept": len(kept),
        "keep_rate": len(kept) / max(1, len(cands)),
        "class_balance": {name: counts[c] / total for c, name in enumerate(("none", *fingers))},
        # How often each fingertip claims points in a kept grasp (a grasp may use 2-5 fingers).
        "finger_in_contact": {
            name: float(np.mean([c["label_counts"][i + 1] > 0 for c in kept])) if kept else 0.0
            for i, name in enumerate(fingers)
        },
        # Beside the protocol that keeps grasps: how the kept ones hold (None for logs made without it).
        "kept_strict_success": _mean_of(kept, "strict_success"),
        "kept_force_closure": _mean_of(kept, "force_closure"),
        "kept_means": {
            key: float(np.mean([c[key] for c in kept])) if kept else None
            for key in ("volume_cm3", "depth_cm", "displacement_cm")
        },
        "seconds_total": float(sum(r["seconds"] for r in recs)),
        "seconds_last_session": session_s,
        "config": {
            "attempts_per_object": cfg.attempts_per_object,
            "points": cfg.points,
            "seed": cfg.seed,
            "dcog": asdict(cfg.dcog),
            "evaluation": cfg.evaluation.protocol(),
            "hand_model": cfg.hand_model,
            "styles": cfg.styles,
            "proposer": cfg.proposer,
            "cvae_weights": cfg.cvae_weights,
            "cvae_weights_hash": None if cfg.cvae_weights is None else file_hash(cfg.cvae_weights),
            "view": cfg.view,
            "annotation": {"k_per_3000": 50, "max_distance_m": ANNOTATION_MAX_DISTANCE_M},
        },
    }
    (out_dir / CARD_NAME).write_text(json.dumps(card, indent=1))
    return card
