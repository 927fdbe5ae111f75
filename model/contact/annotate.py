"""Contact-map annotation from a posed hand (GrainGrasp Section III-A).

For every fingertip-region vertex, its K nearest object points are claimed by that finger; a point
claimed by several fingertips goes to the finger with the nearest tip-region vertex. K = 50 for a
3,000-point cloud, scaled with the cloud's size. Labels: 0 none, 1 thumb, 2 index, 3 middle,
4 ring, 5 pinky.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..errors import InputError
from ..hand.topology import FINGERS

K_PER_3000 = 50


def scaled_k(num_points: int, k_per_3000: int = K_PER_3000) -> int:
    """K for a cloud of ``num_points`` points: 50 per 3,000, at least 1."""
    return max(1, int(round(k_per_3000 * num_points / 3000)))


def annotate_contacts(
    points: np.ndarray,
    hand_vertices: np.ndarray,
    tip_regions: dict[str, np.ndarray],
    k: int | None = None,
    max_distance: float | None = None,
) -> np.ndarray:
    """Label object points by the fingertip that touches them.

    points: (N, 3) object cloud; hand_vertices: (V, 3) posed hand in the same frame and units;
    tip_regions: finger name -> vertex ids; k: neighbours per tip vertex (default scaled_k(N));
    max_distance: when given, a tip vertex further than this from the object claims nothing (the
    paper has no such cut; the data engine uses one so fingers off the object leave no labels).
    Returns (N,) int64 labels.
    """
    pts = np.asarray(points, dtype=np.float64)
    hv = np.asarray(hand_vertices, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0:
        raise InputError(f"points must be (N, 3), got {pts.shape}", field="points")
    if hv.ndim != 2 or hv.shape[1] != 3:
        raise InputError(f"hand_vertices must be (V, 3), got {hv.shape}", field="hand_vertices")
    k = scaled_k(len(pts)) if k is None else int(k)
    k = min(k, len(pts))
    tree = cKDTree(pts)
    best = np.full(len(pts), np.inf)
    labels = np.zeros(len(pts), dtype=np.int64)
    for c, f in enumerate(FINGERS, start=1):
        tips = hv[np.asarray(tip_regions[f], dtype=np.int64)]
        d, idx = tree.query(tips, k=k)
        d, idx = d.reshape(len(tips), -1), idx.reshape(len(tips), -1)
        if max_distance is not None:
            near = d[:, 0] <= max_distance
            d, idx = d[near], idx[near]
        if idx.size == 0:
            continue
        claimed = np.unique(idx)
        # Distance from each claimed point to this finger's nearest tip vertex.
        dist = cKDTree(tips).query(pts[claimed], k=1)[0]
        win = dist < best[claimed]
        best[claimed[win]] = dist[win]
        labels[claimed[win]] = c
    return labels
