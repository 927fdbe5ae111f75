"""What the grasp classifier sees: a fixed subset of hand vertices and a subset of object points,
both in metres in a frame centred at the object cloud's centroid (DCoG's internal frame)."""

from __future__ import annotations

import numpy as np

from ..geometry.farthest import farthest_point_ids


def hand_point_ids(rest_vertices: np.ndarray, n: int) -> np.ndarray:
    """The hand vertices the classifier reads: a farthest-point subsample of the rest hand, so the
    same ids serve every pose. rest_vertices: (V, 3) -> (n,) int64."""
    return farthest_point_ids(rest_vertices, n)


def object_point_ids(num_points: int, n: int, seed: int = 0) -> np.ndarray:
    """A random subset of n of the cloud's points (all of them when the cloud is smaller), sorted."""
    rng = np.random.default_rng(seed)
    if num_points <= n:
        return np.arange(num_points)
    return np.sort(rng.choice(num_points, size=n, replace=False))
