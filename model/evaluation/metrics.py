"""One grasp's metrics: penetration volume and depth, simulation displacement, success."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .config import EvaluationConfig
from .force_closure import force_closure
from .hold import hold_gravities, hold_test
from .inputs import validate_mesh
from .meshes import CleaningReport, clean_object_mesh, prepare_hand_mesh
from .penetration import inside_mask, penetration_depth, penetration_volume
from .simulation import drop_displacement, prepared_object


@dataclass(frozen=True)
class GraspMetrics:
    """The protocol's figures for one grasp.

    volume_cm3: penetration volume, cm³; depth_cm: maximum penetration depth, cm;
    displacement_cm: simulation displacement, cm; success: volume_cm3 < success_volume_cm3 and
    displacement_cm < success_displacement_cm. The rest explain them: inside_voxels /
    object_voxels (surface voxels inside the hand / in all), inside_hand_vertices (hand vertices
    inside the object), vhacd_hulls and vhacd_cache_hit, and what cleaning did to the object.
    """

    volume_cm3: float
    depth_cm: float
    displacement_cm: float
    success: bool
    inside_voxels: int
    object_voxels: int
    inside_hand_vertices: int
    vhacd_hulls: int
    vhacd_cache_hit: bool
    object_cleaning: CleaningReport
    epsilon: float = 0.0
    force_closure: bool = False
    closure_contacts: int = 0
    hold_displacements_cm: tuple[float, ...] | None = None
    hold_directions: int | None = None
    strict_success: bool | None = None

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def is_success(volume_cm3: float, displacement_cm: float, config: EvaluationConfig) -> bool:
    return bool(volume_cm3 < config.success_volume_cm3 and displacement_cm < config.success_displacement_cm)


def _fails_strict(volume_cm3: float, drop, config: EvaluationConfig) -> bool:
    """Whether the protocol's own figures already decide strict success as False: too much
    penetration, or a failed drop whose gravity is one of the six hold directions."""
    if volume_cm3 >= config.success_volume_cm3:
        return True
    axis = tuple(float(g) for g in config.simulation.gravity_m_s2)
    six = {tuple(float(x) for x in g) for g in hold_gravities(config.simulation)}
    return axis in six and drop.displacement_cm >= config.success_displacement_cm


def evaluate_grasp(
    hand_vertices: np.ndarray,
    hand_faces: np.ndarray,
    obj_vertices: np.ndarray,
    obj_faces: np.ndarray,
    *,
    config: EvaluationConfig | None = None,
) -> GraspMetrics:
    """Evaluate one grasp under the paper's protocol (GraspTTA's metrics, the paper's thresholds).

    hand_vertices: (V, 3) float, metres, the posed hand in the object's frame; hand_faces: (F, 3)
    int (an open wrist is capped for the inside test); obj_vertices: (V', 3) float, metres;
    obj_faces: (F', 3) int (double-sided or duplicated triangles are cleaned first). Gravity is +y
    in this frame. config: the protocol (default :class:`EvaluationConfig`). Raises InputError,
    naming the argument, for malformed meshes.
    """
    config = config or EvaluationConfig()
    hv, hf = validate_mesh(hand_vertices, hand_faces, "hand")
    ov, of = validate_mesh(obj_vertices, obj_faces, "obj")
    obj = clean_object_mesh(ov, of)
    hand = prepare_hand_mesh(hv, hf)
    vol = penetration_volume(
        hand.vertices, hand.faces, obj.vertices, obj.faces, config.voxel_pitch_m, config.inside_threshold
    )
    inside = inside_mask(hv, obj.vertices, obj.faces, config.inside_threshold)
    depth = penetration_depth(hv, obj.vertices, obj.faces, config.inside_threshold, inside=inside)
    closure = force_closure(hv, obj.vertices, obj.faces, inside, config.closure_friction)
    sim = config.simulation
    with prepared_object(obj.vertices, obj.faces, config.vhacd, config.cache_dir) as prepared:
        drop = drop_displacement(hv, hf, prepared, sim)
        success = is_success(vol.volume_cm3, drop.displacement_cm, config)
        hold = None
        if config.hold_test and (config.hold_failures or not _fails_strict(vol.volume_cm3, drop, config)):
            known = {tuple(float(g) for g in sim.gravity_m_s2): drop.displacement_cm}
            hold = hold_test(hv, hf, prepared, sim, config.success_displacement_cm, known)
        dec = prepared.decomposition
    strict = None if hold is None else bool(vol.volume_cm3 < config.success_volume_cm3 and hold.all_hold)
    if config.hold_test and hold is None:
        strict = False
    return GraspMetrics(
        volume_cm3=vol.volume_cm3,
        depth_cm=depth.depth_cm,
        displacement_cm=drop.displacement_cm,
        success=success,
        inside_voxels=vol.inside_voxels,
        object_voxels=vol.object_voxels,
        inside_hand_vertices=depth.inside_vertices,
        vhacd_hulls=dec.hulls,
        vhacd_cache_hit=dec.cache_hit,
        object_cleaning=obj.report,
        epsilon=closure.epsilon,
        force_closure=closure.force_closure,
        closure_contacts=closure.contacts,
        hold_displacements_cm=None if hold is None else hold.displacements_cm,
        hold_directions=None if hold is None else hold.hold_directions,
        strict_success=strict,
    )
