"""Running one grasp job on a loaded pipeline: the code a worker process executes, whatever the
backend. The pipeline does the work; this module turns its :class:`~model.result.Grasp` into the
JSON-ready dict that is stored (:meth:`~service.jobs.spec.ReturnOptions.trim` then cuts it to
what a request asked for, for every adapter).

Frames and units of the result: vertices, keypoints and trajectory in the caller's frame and
units; MANO parameters metric (``mano_units`` "m") in the caller's axes and origin.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from model.dcog.inputs import unit_scale
from model.hand.topology import FINGERS
from model.pipeline import GraspPipeline
from model.result import MANO_UNITS, Grasp, RankedCandidate

from .spec import GraspSpec


class StopJob(Exception):
    """Raised inside the optimizer's progress callback to stop a job that was cancelled or timed out
    (the SDK's JobCancelled is what its caller then sees)."""

    def __init__(self, reason: str = "cancelled"):
        super().__init__(reason)
        self.reason = reason


#: progress(done, total) where done counts DCoG iterations over all samples.
ProgressFn = Callable[[int, int], None]


def _candidate(c: RankedCandidate) -> dict:
    d = c.candidate
    return {
        "sample": c.sample,
        "direction": d.direction,
        "mano": d.mano.to_dict(),
        "energies": {k: float(v) for k, v in d.energies.items()},
        "classifier_probability": c.classifier_probability,
        "hold_probability": c.hold_probability,
        "penetrating_points": d.penetrating_points,
        "tip_distance_mm": d.tip_distance_mm,
        "plane_clearance": d.plane_clearance,
        "avoid_clearance": d.avoid_clearance,
        "rank": c.rank,
    }


def result_dict(g: Grasp) -> dict:
    """The stored, JSON-ready form of a pipeline's grasp (``contact_maps`` only when more than one
    map was grasped: n_samples > 1, or a second map drawn for one)."""
    return {
        "hand_model": dict(g.hand_model),
        "units": g.units,
        "mano_units": MANO_UNITS,
        "mano": g.mano.to_dict(),
        "chosen": {"sample": g.best.sample, "direction": g.best.direction},
        "candidates": [_candidate(c) for c in g.candidates],
        "contact_map": {
            "labels": g.contact_map.astype(int).tolist(),
            "source": g.contact_source,
            "sample": g.best.sample,
        },
        "contact_maps": [r.contact_map.astype(int).tolist() for r in g.runs] if len(g.runs) > 1 else None,
        "finger_weights": dict(zip(FINGERS, g.finger_weights, strict=True)),
        "plane_clearance": g.best.candidate.plane_clearance,
        "avoid_clearance": g.best.candidate.avoid_clearance,
        "grasps": [
            {"candidate": i, **_candidate(g.candidates[i]), "vertices": np.asarray(g.candidates[i].vertices).tolist()}
            for i in g.selected
        ],
        "diversity": None if g.diversity is None else dict(g.diversity),
        "timings": dict(g.timings),
        "notes": list(g.notes),
        "vertices": np.asarray(g.vertices, dtype=np.float64).tolist(),
        "joints": g.joints.tolist(),
        "trajectory": None if g.trajectory is None else np.asarray(g.trajectory, dtype=np.float32).tolist(),
    }


def run_grasp_job(
    pipeline: GraspPipeline,
    spec: GraspSpec,
    progress: ProgressFn | None = None,
    source: str = "auto",
) -> dict:
    """The job's grasp (:meth:`model.pipeline.GraspPipeline.grasp` with the spec's options: the
    given map or ``n_samples`` draws from ``source``: 'auto' (the default for the kind of input,
    :mod:`model.map_choice`), 'cvae' or 'geometric'), in its stored form."""
    g = pipeline.grasp(
        spec.points,
        spec.units,
        spec.config(),
        n_samples=spec.n_samples,
        contact_map=spec.contact_map,
        source=source,
        progress=progress,
        hand=spec.hand,
        cloud=spec.cloud_options(),
        n_grasps=spec.n_grasps,
    )
    out = result_dict(g)
    out["notes"] = list(spec.notes) + out["notes"]
    if spec.evaluate:
        faces = pipeline.hand(spec.hand).faces
        scale = unit_scale(spec.units)
        for k, i in enumerate(g.selected):
            figures = evaluation_dict(g.candidates[i].vertices * scale, faces, spec.mesh[0] * scale, spec.mesh[1])
            out["grasps"][k]["evaluation"] = figures
        out["evaluation"] = out["grasps"][0]["evaluation"]
    return out


def evaluation_dict(hand_m: np.ndarray, hand_faces: np.ndarray, obj_m: np.ndarray, obj_faces: np.ndarray) -> dict:
    """The paper's metrics, the six-direction hold test and force closure of one hand (V, 3) on the
    object mesh, both metres in the request's axes (gravity of the paper's drop along +y)."""
    from model.evaluation import EvaluationConfig, evaluate_grasp
    from model.evaluation.hold import HOLD_DIRECTIONS

    config = EvaluationConfig(hold_test=True)
    m = evaluate_grasp(hand_m, hand_faces, obj_m, obj_faces, config=config)
    return {
        "success": m.success,
        "volume_cm3": m.volume_cm3,
        "depth_cm": m.depth_cm,
        "displacement_cm": m.displacement_cm,
        "strict_success": m.strict_success,
        "hold_directions": m.hold_directions,
        "hold_displacements_cm": dict(zip(HOLD_DIRECTIONS, m.hold_displacements_cm or (), strict=True)),
        "epsilon": m.epsilon,
        "force_closure": m.force_closure,
        "protocol": config.protocol(),
    }
