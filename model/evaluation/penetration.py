"""Hand-object interpenetration: GraspTTA's penetration volume and the maximum penetration depth.

Both use winding numbers (never ray parity) for the inside test. Only points inside the other
mesh's bounding box are tested: outside a closed mesh's bounding box the winding number is 0, so
skipping them changes nothing and saves most of the work.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.distance import point_mesh_distance
from ..geometry.winding import winding_numbers


@dataclass(frozen=True)
class PenetrationVolume:
    """volume_cm3: inside_voxels × pitch³, cm³; inside_voxels: object surface voxels whose centres
    are inside the hand; object_voxels: all surface voxels of the object; pitch_m: voxel size."""

    volume_cm3: float
    inside_voxels: int
    object_voxels: int
    pitch_m: float


@dataclass(frozen=True)
class PenetrationDepth:
    """depth_cm: largest distance from a hand vertex inside the object to the object's surface, cm
    (0 when none is inside); inside_vertices: how many hand vertices are inside the object."""

    depth_cm: float
    inside_vertices: int


def _in_box(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    lo, hi = vertices.min(0), vertices.max(0)
    pad = 1e-9 * max(1.0, float(np.abs(vertices).max()))
    return np.all((points >= lo - pad) & (points <= hi + pad), axis=1)


def inside_mask(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray, threshold: float = 0.5) -> np.ndarray:
    """(N,) bool: winding number of each point (N, 3) w.r.t. the closed, outward mesh > threshold."""
    pts = np.asarray(points, dtype=np.float64)
    out = np.zeros(len(pts), dtype=bool)
    cand = np.nonzero(_in_box(pts, vertices))[0]
    if len(cand):
        out[cand] = winding_numbers(pts[cand], vertices, faces) > threshold
    return out


def surface_voxel_centres(obj_vertices: np.ndarray, obj_faces: np.ndarray, pitch_m: float) -> np.ndarray:
    """(M, 3) centres of the voxels the object's surface passes through (trimesh ``voxelized``, no
    filling: GraspTTA's volume counts surface voxels only), metres."""
    import trimesh

    mesh = trimesh.Trimesh(obj_vertices, obj_faces, process=False)
    return np.asarray(mesh.voxelized(pitch=pitch_m).points, dtype=np.float64)


def penetration_volume(
    hand_vertices: np.ndarray,
    hand_faces: np.ndarray,
    obj_vertices: np.ndarray,
    obj_faces: np.ndarray,
    pitch_m: float = 0.005,
    threshold: float = 0.5,
) -> PenetrationVolume:
    """GraspTTA's penetration volume.

    hand_*: the closed hand (:func:`~model.evaluation.meshes.prepare_hand_mesh`), (V, 3) metres and
    (F, 3); obj_*: the object, (V', 3) metres and (F', 3). Counts the object's surface voxels whose
    centres have a winding number > threshold w.r.t. the hand.
    """
    centres = surface_voxel_centres(obj_vertices, obj_faces, pitch_m)
    n_in = int(inside_mask(centres, hand_vertices, hand_faces, threshold).sum())
    pitch_cm = pitch_m * 100.0
    return PenetrationVolume(n_in * pitch_cm**3, n_in, len(centres), pitch_m)


def penetration_depth(
    hand_vertices: np.ndarray,
    obj_vertices: np.ndarray,
    obj_faces: np.ndarray,
    threshold: float = 0.5,
    inside: np.ndarray | None = None,
) -> PenetrationDepth:
    """Maximum penetration depth of the hand's vertices into the object.

    hand_vertices: (V, 3) metres; obj_*: the cleaned, outward object (:func:`clean_object_mesh`),
    (V', 3) metres and (F', 3); inside: (V,) bool, the hand vertices inside the object when the
    caller has them already (:func:`inside_mask` with this threshold), else computed here.
    """
    hv = np.asarray(hand_vertices, dtype=np.float64)
    if inside is None:
        inside = inside_mask(hv, obj_vertices, obj_faces, threshold)
    if not inside.any():
        return PenetrationDepth(0.0, 0)
    d = point_mesh_distance(hv[inside], obj_vertices, obj_faces)
    return PenetrationDepth(float(d.max()) * 100.0, int(inside.sum()))
