"""The spread of the simulation displacement under micrometre jitter of the hand.

The drop test is chaotic: moving the hand by 1 µm can change one grasp's displacement by
centimetres. Rerunning it with the hand translated by ``jitter_m`` in random directions shows how
much a single protocol figure can be trusted; report the spread beside it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .config import EvaluationConfig
from .inputs import validate_mesh
from .meshes import clean_object_mesh
from .simulation import drop_displacement, prepared_object


@dataclass(frozen=True)
class DisplacementSpread:
    """displacements_cm: one displacement per jittered run, cm, in run order; median_cm, min_cm,
    max_cm over them; jitter_m: the length of each random translation of the hand, metres; seed."""

    displacements_cm: tuple[float, ...]
    median_cm: float
    min_cm: float
    max_cm: float
    jitter_m: float
    seed: int


def jitter_offsets(n: int, jitter_m: float, seed: int) -> np.ndarray:
    """(n, 3) translations of length jitter_m in uniformly random directions (seeded)."""
    d = np.random.default_rng(seed).normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True) * jitter_m


def displacement_spread(
    hand_vertices: np.ndarray,
    hand_faces: np.ndarray,
    obj_vertices: np.ndarray,
    obj_faces: np.ndarray,
    *,
    config: EvaluationConfig | None = None,
    n: int = 5,
    jitter_m: float = 1e-6,
    seed: int = 0,
) -> DisplacementSpread:
    """Rerun the drop test n times with the whole hand translated by jitter_m (random directions).

    Inputs as for :func:`~model.evaluation.metrics.evaluate_grasp` (metres). The object is
    decomposed once (cached per config.cache_dir). The unjittered protocol figure is not among the
    runs; it is :attr:`GraspMetrics.displacement_cm`.
    """
    config = config or EvaluationConfig()
    if not 1 <= n <= 1000:
        raise InputError(f"n must be in 1..1000, got {n}", field="n")
    if not (jitter_m >= 0 and np.isfinite(jitter_m)):
        raise InputError(f"jitter_m must be finite and >= 0, got {jitter_m}", field="jitter_m")
    hv, hf = validate_mesh(hand_vertices, hand_faces, "hand")
    ov, of = validate_mesh(obj_vertices, obj_faces, "obj")
    obj = clean_object_mesh(ov, of)
    runs = []
    with prepared_object(obj.vertices, obj.faces, config.vhacd, config.cache_dir) as sim_obj:
        for offset in jitter_offsets(n, jitter_m, seed):
            runs.append(drop_displacement(hv + offset, hf, sim_obj, config.simulation).displacement_cm)
    a = np.asarray(runs)
    return DisplacementSpread(tuple(runs), float(np.median(a)), float(a.min()), float(a.max()), jitter_m, seed)
