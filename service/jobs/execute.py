"""Running one grasp job on a loaded pipeline: the code a worker process executes, whatever the
backend. The result is a JSON-ready dict (the stored form; adapters decide what to send).

Frames and units of the result: vertices, keypoints and trajectory in the caller's frame and
units; MANO parameters metric (``mano_units`` "m") in the caller's axes and origin.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import torch

from model.dcog.grasp import GraspCandidate
from model.hand.topology import FINGERS
from model.pipeline import GraspPipeline
from model.ranking import DEFAULT_RULE, best_of, candidate_probabilities

from .spec import GraspSpec


class JobCancelled(Exception):
    """Raised inside the optimizer's progress callback when the job was cancelled or timed out."""

    def __init__(self, reason: str = "cancelled"):
        super().__init__(reason)
        self.reason = reason


#: progress(done, total) where done counts DCoG iterations over all samples.
ProgressFn = Callable[[int, int], None]


def _candidate(c: GraspCandidate, sample: int, probability: float | None, hold: float | None) -> dict:
    e = c.energies
    return {
        "sample": sample,
        "direction": c.direction,
        "mano": c.mano.to_dict(),
        "energies": {k: float(v) for k, v in e.items()},
        "classifier_probability": probability,
        "hold_probability": hold,
        "penetrating_points": c.penetrating_points,
        "tip_distance_mm": c.tip_distance_mm,
    }


def run_grasp_job(
    pipeline: GraspPipeline,
    spec: GraspSpec,
    progress: ProgressFn | None = None,
    source: str = "cvae",
) -> dict:
    """Optimize a hand onto each contact map (the given one, or ``n_samples`` CVAE draws). The
    samples are ranked by :data:`model.ranking.DEFAULT_RULE` (:func:`model.ranking.best_of`), and
    the candidates sample by sample in that order, each sample's in DCoG's own order. source:
    where maps come from without a given one ('cvae', or 'geometric' for the geometric proposer);
    a drawn map gives every finger with a non-zero weight points."""
    t0 = time.perf_counter()
    config = spec.config()
    total = spec.total_iterations
    runs = []
    for s in range(spec.n_samples):
        # One seed per sample: sample s draws z with seed+s and runs DCoG with it.
        cfg = config.with_(seed=spec.seed + s)

        def step(i: int, n: int, s=s) -> None:
            if progress is not None:
                progress(s * spec.iterations + i, total)

        runs.append(
            pipeline.grasp(spec.points, spec.units, cfg, contact_map=spec.contact_map, progress=step, source=source)
        )
    order, rank_notes = best_of(runs, DEFAULT_RULE, pipeline.classifier, spec.points, config.pen_threshold, spec.seed)
    # p(good grasp) and p(holds), read at each final hand whether or not E_net pulled (it is off by
    # default); the hold head is what chose each sample's answer and ranks the samples.
    probs = [_probabilities(pipeline, spec, r, "success") for r in runs]
    holds = [_probabilities(pipeline, spec, r, "hold") for r in runs]
    pooled = [(int(s), c, p, h) for s in order for c, p, h in zip(runs[s].candidates, probs[s], holds[s], strict=True)]
    candidates = [dict(_candidate(c, s, p, h), rank=rank) for rank, (s, c, p, h) in enumerate(pooled)]
    best_sample, best, _, _ = pooled[0]
    run = runs[best_sample]
    keypoints = _keypoints(pipeline, best, run.frame.scale)
    notes: list[str] = rank_notes
    for s, r in enumerate(runs):
        notes += [f"sample {s}: {n}" if spec.n_samples > 1 else n for n in r.notes]
    return {
        "hand_model": dict(run.hand_model),
        "units": spec.units,
        "mano_units": "m",
        "mano": best.mano.to_dict(),
        "chosen": {"sample": best_sample, "direction": best.direction},
        "candidates": candidates,
        "contact_map": {
            "labels": run.contact_map.astype(int).tolist(),
            "source": run.contact_source,
            "sample": best_sample,
        },
        "contact_maps": [r.contact_map.astype(int).tolist() for r in runs] if spec.n_samples > 1 else None,
        "finger_weights": dict(zip(FINGERS, run.finger_weights, strict=True)),
        "timings": {
            "total_s": time.perf_counter() - t0,
            "optimize_s": sum(r.timings["optimize_s"] for r in runs),
        },
        "notes": notes,
        "vertices": np.asarray(best.vertices, dtype=np.float64).tolist(),
        "joints": keypoints.tolist(),
        "trajectory": None if run.trajectory is None else np.asarray(run.trajectory, dtype=np.float32).tolist(),
    }


def _probabilities(pipeline: GraspPipeline, spec: GraspSpec, run, head: str) -> list[float | None]:
    clf = pipeline.classifier
    if clf is None or (head == "hold" and not clf.model.cfg.hold_head):
        return [None] * len(run.candidates)
    return candidate_probabilities(clf, spec.points, run, spec.seed, head).tolist()


def _keypoints(pipeline: GraspPipeline, c: GraspCandidate, scale: float) -> np.ndarray:
    """(21, 3) caller units: the 16 MANO joints then the 5 fingertips of the chosen hand."""
    m = c.mano
    layer = pipeline.layer
    with torch.no_grad():
        out = layer(
            global_orient=torch.as_tensor(m.global_orient)[None],
            hand_pose=torch.as_tensor(m.hand_pose)[None],
            betas=torch.as_tensor(m.betas)[None],
            transl=torch.as_tensor(m.transl)[None],
            return_normals=False,
        )
    return out.keypoints[0].cpu().numpy().astype(np.float64) / scale
