"""Self-penetration of a posed hand: how far the surface sinks into the hand itself.

A vertex penetrates when, nudged 0.5 mm outwards along its normal, it is still inside the hand
(winding number > 0.5): a fingertip pushed into the palm, a thumb through a finger, skin folded
into a flexed joint. Its depth is its distance to the nearest part of the surface outside its own
two-ring neighbourhood, which for a fingertip in the palm is the palm's surface and for a fold the
skin on the other side of the crease.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.distance import point_mesh_distance
from ..geometry.winding import winding_numbers

NUDGE_M = 0.5e-3


@dataclass(frozen=True)
class SelfPenetration:
    """count: penetrating vertices; fraction: of all vertices; max_depth_m / mean_depth_m: metres."""

    count: int
    fraction: float
    max_depth_m: float
    mean_depth_m: float


def _adjacency(faces: np.ndarray, num_vertices: int):
    import scipy.sparse as sp

    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    A = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(num_vertices, num_vertices)).tocsr()
    return A + A.T


def _rings(adjacency, seed: int, k: int) -> np.ndarray:
    """(V,) bool: the seed vertex and its k-ring neighbourhood."""
    mask = np.zeros(adjacency.shape[0], dtype=bool)
    mask[seed] = True
    for _ in range(k):
        mask = mask | (adjacency @ mask.astype(np.float64) > 0)
    return mask


def self_penetration(vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray, rings: int = 2) -> SelfPenetration:
    """vertices, normals: (V, 3) metres / unit; faces: (F, 3) outward-oriented, closed."""
    V = len(vertices)
    w = winding_numbers(vertices + NUDGE_M * normals, vertices, faces)
    inside = np.flatnonzero(w > 0.5)
    depths = []
    adjacency = _adjacency(faces, V) if len(inside) else None
    for i in inside:
        near = _rings(adjacency, i, rings)
        far_faces = faces[~near[faces].any(1)]
        depths.append(float(point_mesh_distance(vertices[i : i + 1], vertices, far_faces)[0]))
    d = np.asarray(depths) if depths else np.zeros(1)
    return SelfPenetration(len(inside), len(inside) / V, float(d.max()), float(d.mean()))
